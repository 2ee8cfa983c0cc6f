"""Lifting dense image features to the BEV grid with measured depth (the lift-splat step of BEVFusion's
DepthLSSTransform when depth is given rather than predicted).

Feature pixel (r, c) of a map at stride s covers the image pixels in rows [s·r, s·(r+1)) and columns
[s·c, s·(c+1)). Its ray is the one through image coordinates (s·(c+0.5), s·(r+0.5)), which is the feature map's
own pixel ray (``beacon.geometry.pixel_rays``) under the intrinsics scaled by 1/s: fx/s, fy/s, cx/s, cy/s.

Depth per feature pixel: the **minimum valid depth** of its s×s pixels, i.e. the nearest surface it sees. A block
that straddles an object's silhouette then lands on the object rather than on the background behind it (which
would smear the object's features onto free floor). A block without any valid depth (0 or non-finite) is dropped,
and so is a point whose agent-frame height lies outside [z_min, z_max]. The remaining features are averaged per
cell (``bev_pool(..., reduce="mean")``); cells no feature reaches are 0.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from beacon.geometry import BEVGrid, bev_pool, unproject_depth

#: Channels that an image branch's ``raw_colour`` appends (:func:`with_raw_colour`).
RGB_CHANNELS = 3


def with_raw_colour(features: torch.Tensor, views: torch.Tensor) -> torch.Tensor:
    """features (N, C, h, w) of views (N, 3, H, W) -> (N, C + 3, h, w): each feature pixel's block's mean R, G, B
    appended (the block H / h a side), so that the lifted F_BEV holds each cell's colour, not learnt (beyond the
    paper; experiments/grounding/)."""
    return torch.cat([features, F.avg_pool2d(views, views.shape[-1] // features.shape[-1])], dim=1)


def lift_to_bev(
    features: torch.Tensor,
    depth: torch.Tensor,
    intrinsics: torch.Tensor,
    cam_to_agent: torch.Tensor,
    grid: BEVGrid,
    z_range: tuple[float, float] = (-0.1, 2.0),
    backend: str = "torch",
) -> torch.Tensor:
    """Splat per-view feature maps onto the BEV grid at the depth of each feature pixel.

    features (B·V, C, h, w) at stride s = H / h = W / w (a whole number), depth (B, V, H, W) z-depth metres,
    intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4) -> (B, C, G, G); differentiable w.r.t. ``features``.
    """
    batch, views, height, width = depth.shape
    n, channels, h, w = features.shape
    if n != batch * views:
        raise ValueError(f"features hold {n} maps but depth has B·V = {batch}·{views}; pass features (B·V, C, h, w)")
    stride = height // h
    if stride < 1 or h * stride != height or w * stride != width:
        raise ValueError(
            f"the feature map {h}×{w} must tile the {height}×{width} image at one whole-number stride in both axes"
        )
    z_min, z_max = z_range

    depth = torch.nan_to_num(depth.float(), nan=0.0, posinf=0.0, neginf=0.0)
    masked = torch.where(depth > 0, depth, torch.full_like(depth, float("inf")))
    block_depth = -F.max_pool2d(-masked.view(n, 1, height, width), stride)  # min over each s×s block
    block_depth = block_depth.view(batch, views, h, w)
    has_depth = torch.isfinite(block_depth)
    block_depth = torch.where(has_depth, block_depth, torch.zeros_like(block_depth))

    scale = torch.tensor([1.0 / stride, 1.0 / stride, 1.0], dtype=intrinsics.dtype, device=intrinsics.device)
    points = unproject_depth(block_depth, intrinsics * scale[:, None], cam_to_agent)  # (B, V, h, w, 3)
    keep = has_depth & (points[..., 2] >= z_min) & (points[..., 2] <= z_max)

    per_pixel = features.view(batch, views, channels, h, w).permute(0, 1, 3, 4, 2)  # (B, V, h, w, C)
    batch_index = torch.arange(batch, device=depth.device).view(batch, 1, 1, 1).expand(keep.shape)
    return bev_pool(per_pixel[keep], points[keep][:, :2], grid, "mean", batch_index[keep], batch, backend)

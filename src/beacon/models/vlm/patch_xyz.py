"""The agent-frame 3D position of every vision patch, from depth (the input of the 3D position encoding)."""

from __future__ import annotations

import torch

from beacon.geometry import unproject_depth


def patch_positions(
    depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor, grid: tuple[int, int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per patch, the coordinate-wise median of the agent-frame points of its valid depth pixels.

    depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4), grid (h, w) patches per view
    (H and W divisible by them) -> xyz (B·V, h·w, 3) metres and valid (B·V, h·w) bool. The median is robust to
    the depth edges a patch straddles; a patch without valid depth gets xyz 0 and valid False.
    """
    batch, views, height, width = depth.shape
    rows, cols = grid
    if height % rows or width % cols:
        raise ValueError(f"image {height}×{width} is not divisible into {rows}×{cols} patches")
    points = unproject_depth(depth, intrinsics, cam_to_agent)  # (B, V, H, W, 3)
    points = torch.where((depth > 0)[..., None], points, torch.full_like(points, float("nan")))
    ph, pw = height // rows, width // cols
    patches = points.reshape(batch * views, rows, ph, cols, pw, 3).permute(0, 1, 3, 2, 4, 5)
    patches = patches.reshape(batch * views, rows * cols, ph * pw, 3)
    xyz = torch.nanmedian(patches, dim=2).values
    valid = ~torch.isnan(xyz).any(dim=-1)
    return torch.nan_to_num(xyz, nan=0.0), valid

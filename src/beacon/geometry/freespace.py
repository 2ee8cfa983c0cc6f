"""The free-space cue M: which BEV cells the current depth shows to be free (the paper's ray-casting cue).

Every valid pixel defines a ray from its camera centre to its 3D hit point. Walking the ray at steps of
``step_m`` along the ground plane, each sample before the hit that lies between the floor and ``max_height_m``
counts one *free* observation for the cell under it (the hit's own cell excluded). The hit itself counts one
*free* observation when it is on the floor (z ≤ ``floor_height_m``) and one *hit* observation otherwise.

M = free / (free + hit) per cell, in [0, 1]; 0 where no ray says anything (unobserved, e.g. behind an obstacle).
"""

from __future__ import annotations

import torch

from beacon.geometry.bev_grid import BEVGrid
from beacon.geometry.camera import unproject_depth


def freespace_from_depth(
    depth: torch.Tensor,
    intrinsics: torch.Tensor,
    cam_to_agent: torch.Tensor,
    grid: BEVGrid,
    step_m: float | None = None,
    pixel_stride: int = 1,
    floor_height_m: float = 0.1,
    max_height_m: float = 2.0,
    chunk_rays: int = 1 << 15,
) -> torch.Tensor:
    """Directly observed free space.

    depth (V, H, W) or (B, V, H, W) z-depth metres (0 or non-finite = invalid), intrinsics (..., V, 3, 3),
    cam_to_agent (..., V, 4, 4) -> (G, G) or (B, G, G) float in [0, 1]. ``step_m`` defaults to half a cell;
    ``pixel_stride`` > 1 casts every k-th pixel's ray in both image axes.
    """
    batched = depth.dim() == 4
    if not batched:
        depth, intrinsics, cam_to_agent = depth[None], intrinsics[None], cam_to_agent[None]
    if depth.dim() != 4:
        raise ValueError(f"depth must be (V, H, W) or (B, V, H, W), got {tuple(depth.shape)}")
    step = grid.cell_m / 2.0 if step_m is None else step_m
    batch_size = depth.shape[0]
    cells = grid.size * grid.size

    depth = torch.nan_to_num(depth.float(), nan=0.0, posinf=0.0, neginf=0.0)
    points = unproject_depth(depth, intrinsics.float(), cam_to_agent.float())
    points = points[:, :, ::pixel_stride, ::pixel_stride]
    valid = depth[:, :, ::pixel_stride, ::pixel_stride] > 0
    origins = cam_to_agent[..., :3, 3].float()[:, :, None, None, :].expand_as(points)
    batch = torch.arange(batch_size, device=depth.device).view(-1, 1, 1, 1).expand(valid.shape)

    hits, starts, ray_batch = points[valid], origins[valid], batch[valid]  # (R, 3), (R, 3), (R,)
    hit_flat, hit_in_grid = grid.flat_index(hits[:, :2])
    hit_flat = hit_flat + ray_batch * cells
    on_floor = hits[:, 2] <= floor_height_m

    free = torch.bincount(hit_flat[hit_in_grid & on_floor], minlength=batch_size * cells).float()
    blocked = torch.bincount(hit_flat[hit_in_grid & ~on_floor], minlength=batch_size * cells).float()

    hit_cell = torch.where(hit_in_grid, hit_flat, torch.full_like(hit_flat, -1))

    # Samples beyond the grid's corners are dropped anyway, so rays are only walked that far.
    camera_offset = float(torch.linalg.vector_norm(cam_to_agent[..., :2, 3].float(), dim=-1).max())
    max_range = grid.extent_m * 2.0**0.5 + camera_offset
    num_samples = max(1, int(max_range / step) + 1)
    distances = (torch.arange(num_samples, device=depth.device, dtype=torch.float32) + 0.5) * step  # (S,)
    for begin in range(0, hits.shape[0], chunk_rays):
        end = begin + chunk_rays
        start, delta = starts[begin:end], hits[begin:end] - starts[begin:end]
        length = torch.linalg.vector_norm(delta[:, :2], dim=1).clamp_min(1e-9)  # (r,)
        t = distances[None, :] / length[:, None]  # (r, S)
        samples = start[:, None, :] + t[..., None] * delta[:, None, :]  # (r, S, 3)
        flat, in_grid = grid.flat_index(samples[..., :2])
        flat = flat + ray_batch[begin:end, None] * cells
        keep = (
            (t < 1.0)
            & in_grid
            & (samples[..., 2] >= 0.0)
            & (samples[..., 2] <= max_height_m)
            & (flat != hit_cell[begin:end, None])
        )
        free += torch.bincount(flat[keep], minlength=batch_size * cells).float()

    observed = free + blocked
    cue = torch.where(observed > 0, free / observed.clamp_min(1.0), torch.zeros_like(free))
    cue = cue.view(batch_size, grid.size, grid.size)
    return cue if batched else cue[0]

"""The free-space cue M: which BEV cells the current depth shows to be free (the paper's ray-casting cue).

Every valid pixel defines a ray from its camera centre to its 3D hit point. Walking the ray at steps of
``step_m`` along the ground plane, each sample before the hit that lies between the floor and ``max_height_m``
counts one *free* observation for the cell under it (the hit's own cell excluded). The hit itself counts one
*free* observation when it is on the floor (z ≤ ``floor_height_m``) and one *hit* observation otherwise.

M = free / (free + hit) per cell, in [0, 1]; 0 where no ray says anything (unobserved, e.g. behind an obstacle).

Two ways to count the free samples, chosen per call: ``rays`` walks every ray (any rig); ``columns`` — for level
cameras (image columns are vertical planes), used whenever the rig is level — walks each image column once,
since all rays of a column share their ground-plane direction and so their sample positions; a ray then only
decides which contiguous range of its column's samples it counts (before the hit, within the height band, before
its hit cell), and the ranges are summed with a difference array. The two agree up to the rounding of sample
positions that fall exactly on a cell border (tests/geometry/test_freespace.py; docs/benchmarks.md times them).
"""

from __future__ import annotations

import math

import torch

from beacon.geometry.bev_grid import BEVGrid
from beacon.geometry.camera import unproject_depth

METHODS = ("auto", "rays", "columns")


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
    method: str = "auto",
) -> torch.Tensor:
    """Directly observed free space.

    depth (V, H, W) or (B, V, H, W) z-depth metres (0 or non-finite = invalid), intrinsics (..., V, 3, 3),
    cam_to_agent (..., V, 4, 4) -> (G, G) or (B, G, G) float in [0, 1]. ``step_m`` defaults to half a cell;
    ``pixel_stride`` > 1 casts every k-th pixel's ray in both image axes. ``method``: "auto" (columns when every
    camera is level, rays otherwise), "rays" or "columns" (refused for a rig that is not level).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    batched = depth.dim() == 4
    if not batched:
        depth, intrinsics, cam_to_agent = depth[None], intrinsics[None], cam_to_agent[None]
    if depth.dim() != 4:
        raise ValueError(f"depth must be (V, H, W) or (B, V, H, W), got {tuple(depth.shape)}")
    step = grid.cell_m / 2.0 if step_m is None else step_m
    batch_size = depth.shape[0]
    cells = grid.size * grid.size
    cam_to_agent = cam_to_agent.float()

    depth = torch.nan_to_num(depth.float(), nan=0.0, posinf=0.0, neginf=0.0)
    points = unproject_depth(depth, intrinsics.float(), cam_to_agent)
    points = points[:, :, ::pixel_stride, ::pixel_stride]
    valid = depth[:, :, ::pixel_stride, ::pixel_stride] > 0

    hits = points[valid]  # (R, 3)
    hit_flat, hit_in_grid = grid.flat_index(hits[:, :2])
    ray_batch = torch.arange(batch_size, device=depth.device).view(-1, 1, 1, 1).expand(valid.shape)[valid]
    hit_flat = hit_flat + ray_batch * cells
    on_floor = hits[:, 2] <= floor_height_m
    free = torch.bincount(hit_flat[hit_in_grid & on_floor], minlength=batch_size * cells).float()
    blocked = torch.bincount(hit_flat[hit_in_grid & ~on_floor], minlength=batch_size * cells).float()
    hit_cell = torch.where(hit_in_grid, hit_flat, torch.full_like(hit_flat, -1))

    # Samples beyond the grid's corners are dropped anyway, so rays are only walked that far.
    camera_offset = float(torch.linalg.vector_norm(cam_to_agent[..., :2, 3], dim=-1).max())
    max_range = grid.extent_m * 2.0**0.5 + camera_offset
    num_samples = max(1, int(max_range / step) + 1)
    distances = (torch.arange(num_samples, device=depth.device, dtype=torch.float32) + 0.5) * step  # (S,)
    band = (0.0, max_height_m)

    level = is_level(cam_to_agent)
    if method == "columns" and not level:
        raise ValueError("method='columns' needs level cameras (no pitch or roll); use method='rays'")
    if method == "rays" or not level:
        free += _free_samples_by_ray(
            points, valid, cam_to_agent, grid, distances, band, hit_cell, ray_batch, chunk_rays
        )
    else:
        free += _free_samples_by_column(points, valid, cam_to_agent, grid, distances, band, hit_cell, step)

    observed = free + blocked
    cue = torch.where(observed > 0, free / observed.clamp_min(1.0), torch.zeros_like(free))
    cue = cue.view(batch_size, grid.size, grid.size)
    return cue if batched else cue[0]


def is_level(cam_to_agent: torch.Tensor, tolerance: float = 1e-6) -> bool:
    """Whether every camera's x (image right) and z (optical) axes are horizontal: image columns are then
    vertical planes through the camera centre. cam_to_agent (..., 4, 4)."""
    rotation = cam_to_agent[..., :3, :3]
    return bool((rotation[..., 2, 0].abs() <= tolerance).all() and (rotation[..., 2, 2].abs() <= tolerance).all())


def _origins(cam_to_agent: torch.Tensor, shape: torch.Size) -> torch.Tensor:
    """Camera centres broadcast to every pixel: (B, V, h, w, 3)."""
    return cam_to_agent[..., :3, 3][:, :, None, None, :].expand(*shape, 3)


def _free_samples_by_ray(points, valid, cam_to_agent, grid, distances, band, hit_cell, ray_batch, chunk_rays):
    """Free-sample counts (B·G²,) walking every ray: R × S samples."""
    cells = grid.size * grid.size
    hits, starts = points[valid], _origins(cam_to_agent, valid.shape)[valid]
    free = torch.zeros(points.shape[0] * cells, device=points.device)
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
            & (samples[..., 2] >= band[0])
            & (samples[..., 2] <= band[1])
            & (flat != hit_cell[begin:end, None])
        )
        free += torch.bincount(flat[keep], minlength=free.numel()).float()
    return free


def _free_samples_by_column(points, valid, cam_to_agent, grid, distances, band, hit_cell, step):
    """Free-sample counts (B·G²,) walking each image column once (level cameras): C × S samples plus R ranges."""
    batch_size, views, _, width, _ = points.shape
    cells, num_samples = grid.size * grid.size, distances.numel()
    origins = _origins(cam_to_agent, valid.shape)
    delta = points - origins  # (B, V, h, w, 3)
    length = torch.linalg.vector_norm(delta[..., :2], dim=-1)  # (B, V, h, w)

    # The ground-plane direction of each column, from its longest ray (any valid ray gives the same up to rounding).
    column_length, row = (length * valid).max(dim=2)  # (B, V, w)
    column_delta = torch.gather(delta[..., :2], 2, row[:, :, None, :, None].expand(-1, -1, 1, -1, 2))[:, :, 0]
    direction = column_delta / column_length.clamp_min(1e-9)[..., None]  # (B, V, w, 2)
    start = cam_to_agent[..., :2, 3][:, :, None, :]  # (B, V, 1, 2)
    samples = start[..., None, :] + distances[:, None] * direction[..., None, :]  # (B, V, w, S, 2)
    flat, in_grid = grid.flat_index(samples.reshape(-1, 2))
    device = points.device
    batch = (
        torch.arange(batch_size, device=device)
        .view(-1, 1, 1, 1)
        .expand(batch_size, views, width, num_samples)
        .reshape(-1)
    )
    flat = (flat + batch * cells).view(-1, num_samples)  # (C, S)
    in_grid = in_grid.view(-1, num_samples)

    # Each valid ray's range [first, end) of its column's samples.
    column = (
        torch.arange(batch_size * views, device=device).view(batch_size, views, 1, 1) * width
        + torch.arange(width, device=device)
    ).expand(valid.shape)[valid]  # (R,)
    ray_length = length[valid].clamp_min(1e-9)
    slope = delta[..., 2][valid] / ray_length  # height change per metre along the ground
    height0 = origins[..., 2][valid]
    before_hit = torch.searchsorted(distances, ray_length.contiguous())  # samples with d < length
    lo, hi = _band_interval(height0, slope, band)
    first = torch.searchsorted(distances, lo.contiguous())  # first d >= lo
    last = torch.searchsorted(distances, hi.contiguous(), right=True)  # first d > hi
    # Samples in the ray's own hit cell form a suffix of [0, before_hit) (a cell is convex): count them back.
    trailing = math.ceil(grid.cell_m * 2.0**0.5 / step) + 1
    back = before_hit[:, None] - 1 - torch.arange(trailing, device=device)  # (R, K)
    inside = back >= 0
    clamped = back.clamp_min(0)
    in_hit_cell = inside & in_grid[column[:, None], clamped] & (flat[column[:, None], clamped] == hit_cell[:, None])
    suffix = in_hit_cell.to(torch.int64).cumprod(dim=1).sum(dim=1)
    end = torch.minimum(torch.minimum(before_hit, last), before_hit - suffix)
    keep = end > first

    marks = torch.zeros(flat.shape[0] * (num_samples + 1), device=device)
    offsets = column[keep] * (num_samples + 1)
    marks.index_add_(0, offsets + first[keep], torch.ones(int(keep.sum()), device=device))
    marks.index_add_(0, offsets + end[keep], -torch.ones(int(keep.sum()), device=device))
    counts = marks.view(-1, num_samples + 1).cumsum(dim=1)[:, :num_samples]  # (C, S) rays counting each sample
    weights = (counts * in_grid).flatten()
    return torch.bincount(flat.flatten(), weights=weights, minlength=batch_size * cells).float()


def _band_interval(height0: torch.Tensor, slope: torch.Tensor, band: tuple[float, float]):
    """Ground distances [lo, hi] (R,) where height0 + slope · d lies in ``band`` (empty: lo > hi)."""
    low, high = band
    safe = torch.where(slope == 0, torch.ones_like(slope), slope)
    a, b = (low - height0) / safe, (high - height0) / safe
    inside = (height0 >= low) & (height0 <= high)
    inf = torch.full_like(slope, math.inf)
    lo = torch.where(slope > 0, a, torch.where(slope < 0, b, torch.where(inside, -inf, inf)))
    hi = torch.where(slope > 0, b, torch.where(slope < 0, a, torch.where(inside, inf, -inf)))
    return lo, hi

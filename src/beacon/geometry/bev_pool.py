"""BEV pooling: splat per-point features onto the BEV grid (the "lift-splat" pooling step).

With measured depth, lifting is a scatter: every pixel's feature goes to the cell under its 3D point.
"""

from __future__ import annotations

import torch

from beacon.geometry.bev_grid import BEVGrid
from beacon.geometry.scatter import Reduce, ScatterBackend, get_backend


def check_batch_index(batch_index: torch.Tensor, n: int, batch_size: int) -> None:
    """Raise a clear error unless batch_index is (n,) with values in [0, batch_size)."""
    if batch_index.shape != (n,):
        raise ValueError(f"batch_index must be ({n},), got {tuple(batch_index.shape)}")
    if n and (int(batch_index.min()) < 0 or int(batch_index.max()) >= batch_size):
        raise ValueError(
            f"batch_index values must lie in [0, {batch_size}), got [{int(batch_index.min())}, "
            f"{int(batch_index.max())}]; pass batch_size"
        )


def bev_pool(
    features: torch.Tensor,
    xy: torch.Tensor,
    grid: BEVGrid,
    reduce: Reduce = "sum",
    batch_index: torch.Tensor | None = None,
    batch_size: int = 1,
    backend: str | ScatterBackend = "torch",
) -> torch.Tensor:
    """Pool point features into BEV cells.

    features (N, C), xy (N, 2) agent-frame metres, batch_index (N,) long in [0, batch_size) or None (all 0)
    -> (B, C, G, G). Points outside the grid are dropped; empty cells are 0; differentiable w.r.t. features.
    """
    if features.dim() != 2 or xy.shape != (features.shape[0], 2):
        raise ValueError(f"expected features (N, C) and xy (N, 2), got {tuple(features.shape)}, {tuple(xy.shape)}")
    cells = grid.size * grid.size
    flat, valid = grid.flat_index(xy)
    if batch_index is not None:
        check_batch_index(batch_index, features.shape[0], batch_size)
        flat = flat + batch_index.long() * cells
    if not bool(valid.all()):
        features, flat = features[valid], flat[valid]
    pooled = get_backend(backend).scatter(features, flat, batch_size * cells, reduce)
    return pooled.view(batch_size, grid.size, grid.size, -1).permute(0, 3, 1, 2).contiguous()

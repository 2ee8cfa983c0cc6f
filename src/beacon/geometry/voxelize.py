"""Dynamic voxelisation without spconv: ``unique`` over voxel keys, then segment reductions.

Voxel (b, k, i, j): batch b, height bin k = floor((z − z_min) / (z_max − z_min) · Z) for z ∈ [z_min, z_max),
and BEV cell (i, j) of the grid. Points outside the grid or the height range are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from beacon.geometry.bev_grid import BEVGrid
from beacon.geometry.bev_pool import check_batch_index
from beacon.geometry.scatter import ScatterBackend, get_backend


@dataclass
class Voxels:
    """Occupied voxels of a batch of point clouds (sparse form) with dense views.

    coords (M, 4) long (b, k, i, j), sorted; counts (M,) points per voxel; features (M, C) mean point feature
    (C = 0 when no features were given); point_voxel (N,) index into the M voxels, −1 for dropped points.
    """

    coords: torch.Tensor
    counts: torch.Tensor
    features: torch.Tensor
    point_voxel: torch.Tensor
    batch_size: int
    z_bins: int
    grid_size: int

    def _dense(self, values: torch.Tensor) -> torch.Tensor:
        """values (M, C) -> (B, C, Z, G, G), zeros where no voxel."""
        b, k, i, j = self.coords.unbind(dim=1)
        shape = (self.batch_size, self.z_bins, self.grid_size, self.grid_size, values.shape[1])
        dense = values.new_zeros(shape)
        dense[b, k, i, j] = values
        return dense.permute(0, 4, 1, 2, 3).contiguous()

    def occupancy(self) -> torch.Tensor:
        """(B, 1, Z, G, G) float: 1 where a voxel holds at least one point."""
        return self._dense(torch.ones(self.coords.shape[0], 1, device=self.coords.device))

    def point_count(self) -> torch.Tensor:
        """(B, 1, Z, G, G) float: number of points per voxel."""
        return self._dense(self.counts[:, None].float())

    def mean_features(self) -> torch.Tensor:
        """(B, C, Z, G, G): mean feature of the points in each voxel."""
        return self._dense(self.features)


def voxelize(
    points: torch.Tensor,
    grid: BEVGrid,
    z_min: float,
    z_max: float,
    z_bins: int,
    features: torch.Tensor | None = None,
    batch_index: torch.Tensor | None = None,
    batch_size: int = 1,
    backend: str | ScatterBackend = "torch",
) -> Voxels:
    """Voxelise points (N, 3) in the agent frame, optionally with features (N, C) and batch_index (N,)."""
    if points.dim() != 2 or points.shape[1] != 3:
        raise ValueError(f"expected points (N, 3), got {tuple(points.shape)}")
    if not z_max > z_min or z_bins < 1:
        raise ValueError(f"need z_max > z_min and z_bins >= 1, got {z_min}, {z_max}, {z_bins}")
    n = points.shape[0]
    if features is not None and features.shape[0] != n:
        raise ValueError(f"features must have {n} rows, got {tuple(features.shape)}")
    device = points.device
    if batch_index is None:
        batch = torch.zeros(n, dtype=torch.long, device=device)
    else:
        check_batch_index(batch_index, n, batch_size)
        batch = batch_index.long()

    ij = grid.xy_to_cell(points[:, :2])
    k = torch.floor((points[:, 2] - z_min) / (z_max - z_min) * z_bins).long()
    valid = grid.cell_in_bounds(ij) & (k >= 0) & (k < z_bins)
    g = grid.size
    key = ((batch * z_bins + k) * g + ij[:, 0]) * g + ij[:, 1]

    unique_keys, inverse, counts = torch.unique(key[valid], return_inverse=True, return_counts=True)
    point_voxel = torch.full((n,), -1, dtype=torch.long, device=device)
    point_voxel[valid] = inverse

    coords = torch.stack(
        [unique_keys // (z_bins * g * g), unique_keys // (g * g) % z_bins, unique_keys // g % g, unique_keys % g],
        dim=1,
    )
    if features is None:
        voxel_features = points.new_zeros(unique_keys.shape[0], 0)
    else:
        voxel_features = get_backend(backend).scatter(features[valid], inverse, unique_keys.shape[0], "mean")
    return Voxels(coords, counts, voxel_features, point_voxel, batch_size, z_bins, g)

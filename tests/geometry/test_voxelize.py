"""Dynamic voxelisation against a naive loop; permutation invariance."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from beacon.geometry import BEVGrid, voxelize
from tests.geometry.test_bev_pool import naive_cell

GRID = BEVGrid(1.0, 0.25)


def naive_voxels(points, features, batch, z_min, z_max, z_bins, grid):
    voxels: dict[tuple[int, int, int, int], list[torch.Tensor]] = {}
    height = (z_max - z_min) / z_bins
    for n in range(points.shape[0]):
        cell = naive_cell(float(points[n, 0]), float(points[n, 1]), grid)
        z = float(points[n, 2])
        k = next((k for k in range(z_bins) if z_min + k * height <= z < z_min + (k + 1) * height), None)
        if cell is not None and k is not None:
            voxels.setdefault((int(batch[n]), k, *cell), []).append(features[n])
    return voxels


def test_matches_naive_loop() -> None:
    n = 400
    points = torch.rand(n, 3, dtype=torch.float64) * torch.tensor([2.6, 2.6, 2.5]) - torch.tensor([1.3, 1.3, 0.25])
    features = torch.randn(n, 2, dtype=torch.float64)
    batch = torch.randint(0, 2, (n,))
    result = voxelize(points, GRID, 0.0, 2.0, 4, features=features, batch_index=batch, batch_size=2)
    expected = naive_voxels(points, features, batch, 0.0, 2.0, 4, GRID)

    assert sorted(map(tuple, result.coords.tolist())) == sorted(expected)
    count = result.point_count()
    occupancy = result.occupancy()
    mean = result.mean_features()
    assert count.shape == (2, 1, 4, 8, 8) and mean.shape == (2, 2, 4, 8, 8)
    assert int(count.sum()) == sum(len(v) for v in expected.values())
    assert int(occupancy.sum()) == len(expected)
    for (b, k, i, j), rows in expected.items():
        assert count[b, 0, k, i, j] == len(rows)
        assert torch.allclose(mean[b, :, k, i, j], torch.stack(rows).mean(0))
    dropped = result.point_voxel == -1
    assert int((~dropped).sum()) == int(count.sum())


def test_points_outside_height_range_are_dropped() -> None:
    points = torch.tensor([[0.1, 0.1, -0.01], [0.1, 0.1, 2.0], [0.1, 0.1, 1.99]])
    result = voxelize(points, GRID, 0.0, 2.0, 4)
    assert result.point_voxel.tolist() == [-1, -1, 0]
    assert result.coords.tolist() == [[0, 3, 3, 3]]


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 150), st.integers(0, 10_000))
def test_permutation_invariant(n: int, seed: int) -> None:
    generator = torch.Generator().manual_seed(seed)
    points = torch.rand(n, 3, generator=generator, dtype=torch.float64) * 2.4 - 1.2
    features = torch.rand(n, 3, generator=generator, dtype=torch.float64)
    order = torch.randperm(n, generator=generator)
    a = voxelize(points, GRID, -1.0, 1.0, 5, features=features)
    b = voxelize(points[order], GRID, -1.0, 1.0, 5, features=features[order])
    assert torch.equal(a.coords, b.coords) and torch.equal(a.counts, b.counts)
    assert torch.allclose(a.features, b.features)
    assert torch.equal(a.point_voxel[order], b.point_voxel)


def test_bad_height_range_is_an_error() -> None:
    with pytest.raises(ValueError, match="z_max > z_min"):
        voxelize(torch.zeros(1, 3), GRID, 1.0, 1.0, 4)

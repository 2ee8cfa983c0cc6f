"""bev_pool against a naive loop over points, mass conservation, and backend parity."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from beacon.geometry import BEVGrid, bev_pool, torch_scatter_available

GRID = BEVGrid(1.0, 0.25)  # G = 8


def naive_cell(x: float, y: float, grid: BEVGrid) -> tuple[int, int] | None:
    """The cell whose half-open interval [centre − cell/2, centre + cell/2) contains the point, by search."""
    half = grid.cell_m / 2
    found_i = [i for i in range(grid.size) if grid.extent_m - (i + 0.5) * grid.cell_m - half <= x]
    found_i = [i for i in found_i if x < grid.extent_m - (i + 0.5) * grid.cell_m + half]
    found_j = [j for j in range(grid.size) if grid.extent_m - (j + 0.5) * grid.cell_m - half <= y]
    found_j = [j for j in found_j if y < grid.extent_m - (j + 0.5) * grid.cell_m + half]
    return (found_i[0], found_j[0]) if found_i and found_j else None


def naive_pool(features, xy, batch, batch_size, grid, reduce):
    out = torch.zeros(batch_size, features.shape[1], grid.size, grid.size, dtype=features.dtype)
    members: dict[tuple[int, int, int], list[torch.Tensor]] = {}
    for n in range(features.shape[0]):
        cell = naive_cell(float(xy[n, 0]), float(xy[n, 1]), grid)
        if cell is not None:
            members.setdefault((int(batch[n]), *cell), []).append(features[n])
    for (b, i, j), rows in members.items():
        stacked = torch.stack(rows)
        out[b, :, i, j] = {"sum": stacked.sum(0), "mean": stacked.mean(0), "max": stacked.max(0).values}[reduce]
    return out


@pytest.mark.parametrize("reduce", ["sum", "mean", "max"])
def test_matches_naive_loop_with_batches_and_dropped_points(reduce: str) -> None:
    n = 300
    xy = torch.rand(n, 2, dtype=torch.float64) * 2.6 - 1.3  # some points fall outside [−1, 1)
    features = torch.randn(n, 3, dtype=torch.float64)
    batch = torch.randint(0, 3, (n,))
    pooled = bev_pool(features, xy, GRID, reduce, batch_index=batch, batch_size=3)
    assert pooled.shape == (3, 3, 8, 8)
    assert torch.allclose(pooled, naive_pool(features, xy, batch, 3, GRID, reduce))


def test_a_point_lands_where_design_says() -> None:
    pooled = bev_pool(torch.tensor([[2.0]]), torch.tensor([[0.8, -0.3]]), GRID)
    # x = 0.8 -> row 0 (front edge), y = −0.3 -> column 5 (right of centre): [−0.5, −0.25)
    assert pooled[0, 0].nonzero().tolist() == [[0, 5]]


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 200), st.integers(1, 4), st.integers(0, 10_000))
def test_sum_conserves_mass_of_points_inside(n: int, channels: int, seed: int) -> None:
    generator = torch.Generator().manual_seed(seed)
    xy = torch.rand(n, 2, generator=generator, dtype=torch.float64) * 3 - 1.5
    features = torch.rand(n, channels, generator=generator, dtype=torch.float64)
    pooled = bev_pool(features, xy, GRID, "sum")
    inside = GRID.in_bounds(xy)
    assert torch.allclose(pooled.sum(dim=(0, 2, 3)), features[inside].sum(0))


def test_gradient_reaches_points_inside_only() -> None:
    xy = torch.tensor([[0.1, 0.1], [5.0, 0.0], [-0.9, 0.9]])
    features = torch.ones(3, 2, requires_grad=True)
    bev_pool(features, xy, GRID, "sum").sum().backward()
    assert features.grad.tolist() == [[1.0, 1.0], [0.0, 0.0], [1.0, 1.0]]


def test_batch_index_out_of_range_is_an_error() -> None:
    with pytest.raises(ValueError, match="pass batch_size"):
        bev_pool(torch.ones(2, 1), torch.zeros(2, 2), GRID, batch_index=torch.tensor([0, 2]), batch_size=2)


@pytest.mark.skipif(not torch_scatter_available(), reason="torch-scatter not installed")
@pytest.mark.parametrize("reduce", ["sum", "mean", "max"])
def test_backends_agree(reduce: str) -> None:
    grid = BEVGrid(6.4, 0.2)
    xy = torch.rand(20000, 2) * 14 - 7
    features = torch.randn(20000, 8)
    batch = torch.randint(0, 2, (20000,))
    a = bev_pool(features, xy, grid, reduce, batch, 2, backend="torch")
    b = bev_pool(features, xy, grid, reduce, batch, 2, backend="torch_scatter")
    assert torch.allclose(a, b, atol=1e-5)

"""Geodesic distances: hand-worked grids and a naive Dijkstra in pure Python."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import torch

from beacon.geometry import geodesic_distance

SQRT2 = math.sqrt(2.0)


def naive_dijkstra(traversable: np.ndarray, source: tuple[int, int], cell: float) -> np.ndarray:
    height, width = traversable.shape
    dist = np.full((height, width), np.inf)
    if not traversable[source]:
        return dist
    dist[source] = 0.0
    queue = [(0.0, source)]
    while queue:
        d, (i, j) = heapq.heappop(queue)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                ni, nj = i + di, j + dj
                if (di, dj) == (0, 0) or not (0 <= ni < height and 0 <= nj < width) or not traversable[ni, nj]:
                    continue
                if di and dj and not (traversable[i + di, j] and traversable[i, j + dj]):
                    continue  # no corner cutting
                nd = d + cell * (SQRT2 if di and dj else 1.0)
                if nd < dist[ni, nj]:
                    dist[ni, nj] = nd
                    heapq.heappush(queue, (nd, (ni, nj)))
    return dist


def test_open_grid_by_hand() -> None:
    free = torch.ones(5, 5, dtype=torch.bool)
    d = geodesic_distance(free, torch.tensor([0, 0]), 0.1)
    assert d.shape == (5, 5)
    assert d[0, 4].item() == pytest.approx(0.4)
    assert d[4, 4].item() == pytest.approx(0.4 * SQRT2)
    assert d[2, 4].item() == pytest.approx(0.2 * SQRT2 + 0.2)  # two diagonals, two straight


def test_around_a_wall_and_through_a_one_cell_gap() -> None:
    # Column 2 is a wall with one gap at row 4:
    #   . . # . .
    #   . . # . .
    #   . . # . .
    #   . . # . .
    #   . . . . .
    free = np.ones((5, 5), dtype=bool)
    free[0:4, 2] = False
    d = geodesic_distance(free, (0, 0), 1.0)
    # (0,0) -> (4,1): one diagonal + three straight. Entering and leaving the gap (4,2) diagonally would cut
    # the wall's corner (3,2), so (4,1) -> (4,2) -> (4,3) are straight steps; then four straight up to (0,3).
    assert d[0, 3].item() == pytest.approx(SQRT2 + 3 + 2 + 4)
    assert math.isinf(d[0, 2].item())  # inside the wall
    assert d[0, 1].item() == pytest.approx(1.0)  # Euclidean and geodesic agree on the same side


def test_no_corner_cutting() -> None:
    # Free cells touching only diagonally, both orthogonal neighbours blocked: unreachable.
    free = np.array([[True, False], [False, True]])
    d = geodesic_distance(free, (0, 0), 1.0)
    assert math.isinf(d[1, 1].item())
    # One orthogonal neighbour open is still not enough for the diagonal step: the path goes around it.
    free = np.array([[True, True], [False, True]])
    d = geodesic_distance(free, (0, 0), 1.0)
    assert d[1, 1].item() == pytest.approx(2.0)


def test_non_traversable_source_and_unreachable_cells_are_inf() -> None:
    free = np.ones((4, 4), dtype=bool)
    free[:, 1] = False
    d = geodesic_distance(free, (0, 1), 1.0)
    assert torch.isinf(d).all()
    d = geodesic_distance(free, (0, 0), 1.0)
    assert torch.isinf(d[:, 2:]).all() and torch.isfinite(d[:, 0]).all()


def test_source_outside_the_map_is_an_error() -> None:
    with pytest.raises(ValueError, match="outside"):
        geodesic_distance(np.ones((4, 4), dtype=bool), (4, 0), 1.0)


@pytest.mark.parametrize("seed", range(5))
def test_matches_naive_dijkstra_on_random_maps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((24, 24)) > 0.3
    sources = np.argwhere(free)[rng.choice(int(free.sum()), 4, replace=False)]
    many = geodesic_distance(free, sources, 0.2)  # (K, G, G) on one map
    assert many.shape == (4, 24, 24)
    for k, source in enumerate(sources):
        expected = naive_dijkstra(free, tuple(source), 0.2)
        np.testing.assert_allclose(many[k].numpy(), expected, rtol=1e-6)


@pytest.mark.parametrize("limit", [0.0, 0.9, 2.5])
def test_a_limited_search_keeps_the_nearer_distances_and_drops_the_rest(limit: float) -> None:
    rng = np.random.default_rng(11)
    free = rng.random((24, 24)) > 0.3
    source = tuple(np.argwhere(free)[5])
    expected = naive_dijkstra(free, source, 0.2)
    limited = geodesic_distance(free, np.array(source), 0.2, limit_m=limit).numpy()
    near = expected <= limit
    assert near.any() and (np.isfinite(expected) & ~near).any()
    np.testing.assert_allclose(limited[near], expected[near], rtol=1e-6)
    assert np.isinf(limited[~near]).all()


def test_batched_maps_with_one_source_each() -> None:
    rng = np.random.default_rng(7)
    maps = rng.random((3, 16, 16)) > 0.25
    sources = np.stack([np.argwhere(m)[0] for m in maps])
    batched = geodesic_distance(torch.from_numpy(maps), torch.from_numpy(sources), 0.1)
    assert batched.shape == (3, 16, 16)
    for k in range(3):
        np.testing.assert_allclose(batched[k].numpy(), naive_dijkstra(maps[k], tuple(sources[k]), 0.1), rtol=1e-6)


def test_a_map_asked_about_again_and_a_changed_one_give_their_own_distances() -> None:
    """The cell graph is remembered per map content: asking again about a map gives its distances, and the same map
    with one cell blocked (same shape, same cell size) gives the blocked map's, never the remembered graph's."""
    free = np.ones((12, 12), dtype=bool)
    free[6, :] = False
    free[6, 3] = True  # a one-cell gap
    source = (0, 0)
    first = geodesic_distance(free, np.array(source), 0.5).numpy()
    again = geodesic_distance(free.copy(), np.array(source), 0.5).numpy()
    np.testing.assert_allclose(first, naive_dijkstra(free, source, 0.5), rtol=1e-6)
    np.testing.assert_array_equal(again, first)
    blocked = free.copy()
    blocked[6, 3] = False
    closed = geodesic_distance(blocked, np.array(source), 0.5).numpy()
    np.testing.assert_allclose(closed, naive_dijkstra(blocked, source, 0.5), rtol=1e-6)
    assert np.isinf(closed[11, 11]) and np.isfinite(first[11, 11])

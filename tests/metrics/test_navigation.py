"""Navigation metrics on hand-worked cases: behind a wall, inside structure, outside the grid, snapping."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.metrics import NavigationMetric, bootstrap_ci, score_points
from beacon.metrics.navigation import per_sample
from tests.geometry.test_geodesic import naive_dijkstra

GRID = BEVGrid(1.0, 0.25)  # G = 8; cell (i, j) centre = (0.875 − 0.25 i, 0.875 − 0.25 j)


def centre(i: int, j: int) -> list[float]:
    return [1.0 - (i + 0.5) * 0.25, 1.0 - (j + 0.5) * 0.25]


def walled_map() -> np.ndarray:
    free = np.ones((8, 8), dtype=bool)
    free[0:7, 4] = False  # a wall in column 4 with a gap at row 7
    return free


def test_behind_a_wall_is_euclidean_close_but_geodesically_far() -> None:
    free = walled_map()
    target, pred = centre(1, 2), centre(1, 5)  # three cells apart, the wall between
    hits = per_sample(torch.tensor([pred]), torch.tensor([target]), torch.from_numpy(free[None]), GRID)
    geodesic = naive_dijkstra(free, (1, 2), 0.25)[1, 5]
    assert geodesic > 1.5  # around the wall through the gap at row 7
    assert hits["euc_acc@1.0"][0] and not hits["euc_acc@0.5"][0]  # 0.75 m apart
    assert not any(hits[f"geo_acc@{t}"][0] for t in (0.5, 1.0, 1.5))
    assert not hits["sir"][0]


def test_inside_structure_outside_the_grid_and_snapping() -> None:
    free = walled_map()
    maps = torch.from_numpy(np.stack([free, free, free]))
    target = torch.tensor([centre(1, 2), centre(1, 2), centre(1, 2)])
    pred = torch.tensor([centre(1, 4), [3.0, 0.0], centre(1, 2)])  # on the wall; outside; exact
    hits = per_sample(pred, target, maps, GRID)
    assert hits["sir"].tolist() == [True, True, False]
    assert hits["geo_acc@1.5"].tolist() == [False, False, True]
    # Snapping the wall prediction moves it to the nearest free cell, (1, 3) or (1, 5) — (1, 3) is tried first and
    # is one cell from the target: a snap hit at 0.5 m.
    assert hits["geo_acc_snap@0.5"][0]
    scores = score_points(pred, target, maps, GRID)
    assert scores["sir"] == pytest.approx(200 / 3) and scores["count"] == 3
    assert scores["geo_acc_mean"] == pytest.approx(100 / 3)


def test_a_non_traversable_target_is_snapped_first() -> None:
    free = walled_map()
    target = torch.tensor([centre(2, 4)])  # on the wall
    pred = torch.tensor([centre(2, 3)])  # the free cell next to it
    hits = per_sample(pred, target, torch.from_numpy(free[None]), GRID)
    assert hits["geo_acc@0.5"][0] and not hits["sir"][0]


def test_perfect_predictions_on_random_maps() -> None:
    rng = np.random.default_rng(0)
    maps = rng.random((20, 8, 8)) > 0.2
    cells = [np.argwhere(m)[rng.integers(int(m.sum()))] for m in maps]
    target = torch.tensor([centre(*c) for c in cells])
    scores = score_points(target, target, torch.from_numpy(maps), GRID)
    assert scores["geo_acc_mean"] == 100 and scores["euc_acc_mean"] == 100 and scores["sir"] == 0


def test_metric_accumulates_like_one_call() -> None:
    rng = np.random.default_rng(1)
    maps = torch.from_numpy(rng.random((10, 8, 8)) > 0.3)
    target = torch.rand(10, 2) * 2 - 1
    pred = target + torch.randn(10, 2) * 0.4
    metric = NavigationMetric(1.0, 0.25)
    metric.update(pred[:4], target[:4], maps[:4])
    metric.update(pred[4:], target[4:], maps[4:])
    assert metric.compute() == score_points(pred, target, maps, GRID)


def test_bootstrap_interval_brackets_the_mean() -> None:
    hits = np.array([1] * 30 + [0] * 70)
    low, high = bootstrap_ci(hits)
    assert low < 30 < high and high - low < 25
    assert all(math.isnan(v) for v in bootstrap_ci(np.array([])))

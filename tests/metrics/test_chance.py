"""Chance levels against naive references: every traversable cell scored one by one, every alternative scored one
by one."""

from __future__ import annotations

import numpy as np
import torch

from beacon.geometry import BEVGrid
from beacon.metrics.chance import chance_levels, random_object, random_object_per_sample, random_traversable
from beacon.metrics.navigation import per_sample, summarise

GRID = BEVGrid(1.6, 0.2)  # G = 8


def _result() -> dict:
    rng = np.random.default_rng(0)
    maps = rng.random((3, GRID.size, GRID.size)) > 0.3
    maps[:, :, 3] = True  # a corridor keeps the maps connected enough to be interesting
    target = torch.tensor([[0.5, -0.3], [1.1, 0.9], [-0.7, 0.1]])
    alternatives = [[[0.5, -0.3], [1.3, 1.3]], None, [[-0.7, 0.1], [0.1, 0.1], [1.5, -1.5]]]
    return {"target": target, "traversable": torch.from_numpy(maps), "alternatives": alternatives}


def test_random_traversable_is_the_mean_over_every_traversable_cell() -> None:
    result = _result()
    expected = []
    for k in range(3):
        cells = np.argwhere(result["traversable"][k].numpy())
        points = GRID.cell_to_xy(torch.from_numpy(cells)).double()
        hits = per_sample(
            points, result["target"][k].expand(len(cells), 2), result["traversable"][k].expand(len(cells), -1, -1), GRID
        )
        expected.append(summarise(hits))
    level = random_traversable(result, GRID)
    for key in ("geo_acc@0.5", "geo_acc@1.5", "euc_acc@1.0", "geo_acc_mean", "sir"):
        assert np.isclose(level[key], np.mean([e[key] for e in expected])), key
    assert level["count"] == 3


def test_random_object_weighs_every_sample_equally() -> None:
    result = _result()
    expected = []
    for k in (0, 2):
        points = torch.tensor(result["alternatives"][k], dtype=torch.float64)
        n = len(points)
        hits = per_sample(points, result["target"][k].expand(n, 2), result["traversable"][k].expand(n, -1, -1), GRID)
        expected.append(summarise(hits))
    level = random_object(result, GRID)
    assert level["count"] == 2
    for key in ("geo_acc@1.0", "euc_acc_mean", "sir"):
        assert np.isclose(level[key], np.mean([e[key] for e in expected])), key
    # The first sample's true target is one of its two choices: at least half its guesses hit.
    assert expected[0]["euc_acc@0.5"] >= 50.0


def test_random_object_per_sample_is_each_samples_share_of_hitting_alternatives() -> None:
    result = _result()
    rows, expected = random_object_per_sample(result, GRID)
    assert rows == [0, 2]
    for position, k in enumerate(rows):
        for key in ("geo_acc@1.0", "euc_acc@0.5", "sir"):
            hits = [
                bool(
                    per_sample(torch.tensor([p]), result["target"][k : k + 1], result["traversable"][k : k + 1], GRID)[
                        key
                    ][0]
                )
                for p in result["alternatives"][k]
            ]
            assert np.isclose(expected[key][position], sum(hits) / len(hits)), (k, key)
    # The first sample's true target is one of its two choices, so at least half of them land on it.
    assert expected["euc_acc@0.5"][0] >= 0.5
    assert random_object_per_sample({**result, "alternatives": [None, None, None]}, GRID) == ([], {})


def test_chance_levels_without_alternatives_leave_random_object_out() -> None:
    result = {**_result(), "alternatives": [None, None, None]}
    levels = chance_levels(result, GRID, 1.0)
    assert set(levels) == {"random_traversable", "straight_ahead"}
    straight = summarise(per_sample(torch.tensor([[1.0, 0.0]] * 3), result["target"], result["traversable"], GRID))
    assert levels["straight_ahead"] == straight

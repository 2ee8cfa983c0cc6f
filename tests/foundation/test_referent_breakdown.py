"""experiments/foundation/referent_breakdown.py: the named category, the seen-pixel count and the per-part figures."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from referent_breakdown import named_category, summary, swap_same_category, swap_summary, twin_parts

from beacon.data.construction import CATEGORY_NAMES


def _number(name: str) -> int:
    return CATEGORY_NAMES.index(name) + 1


def test_the_first_named_category_is_found_whole_word_and_numbered_as_the_category_map():
    assert named_category("stand behind the brown chair") == _number("chair")
    assert named_category("go to the left of the red armchair") == _number("armchair")
    assert named_category("stand in front of the tv stand") == _number("tv stand")
    assert named_category("walk between the lamp and the black table") == _number("lamp")
    with pytest.raises(ValueError, match="no catalogue category"):
        named_category("turn left and walk 2 meters")


def _item(instruction: str, category: np.ndarray, depth: np.ndarray) -> dict:
    """One view looking along the agent's +x axis from the origin (camera x right, y down, z forward)."""
    height, width = depth.shape
    intrinsics = np.array([[2.0, 0.0, width / 2], [0.0, 2.0, height / 2], [0.0, 0.0, 1.0]])
    cam_to_agent = np.array([[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0, 0, 0, 1.0]])
    return {
        "instruction": instruction,
        "depth": depth[None].astype(np.float32),
        "intrinsics": intrinsics[None].astype(np.float32),
        "cam_to_agent": cam_to_agent[None].astype(np.float32),
        "category": category[None].astype(np.uint8),
    }


def test_twin_parts_count_the_named_category_with_depth_near_the_object_and_beyond():
    category = np.zeros((4, 4), dtype=np.uint8)
    category[:, :2] = _number("chair")
    category[:, 2:] = _number("table")
    depth = np.full((4, 4), 2.0)
    depth[0, 0] = 0.0  # a chair pixel without depth
    dataset = [_item("stand behind the brown chair", category, depth), _item("go past the table", category, depth)]
    near = [[[2.0, 0.0]], [[2.0, 0.0]]]
    nowhere = torch.full((2, 2), 50.0)  # where the head points does not change the pixel counts
    # every pixel lies at 2 m ahead, within 2 m of the agent's side: a 3 m radius reaches them all
    seen, beyond, _ = twin_parts(dataset, [0, 1], near, nowhere, 3.0)
    assert seen.tolist() == [7, 8] and beyond.tolist() == [0, 0]
    far = [[[-5.0, 0.0]], [[-5.0, 0.0]]]
    seen, beyond, _ = twin_parts(dataset, [0, 1], far, nowhere, 3.0)
    assert seen.tolist() == [0, 0] and beyond.tolist() == [7, 8]  # the same pixels, now another piece's
    assert twin_parts(dataset, [1], near, nowhere, 3.0)[0].tolist() == [8]  # rows index the dataset


def test_twin_parts_say_whether_the_located_point_is_at_another_piece_of_the_named_category():
    category = np.zeros((4, 4), dtype=np.uint8)
    category[:, :2] = _number("chair")
    depth = np.full((4, 4), 2.0)  # every pixel 2 m ahead, within 3 m of (2, 0)
    dataset = [_item("stand behind the brown chair", category, depth)] * 3
    far = [[[-5.0, 0.0]]] * 3  # the named chair elsewhere: the pixels in view are a twin
    located = torch.tensor([[2.0, 0.0], [-5.0, 0.0], [2.0, 9.0]])  # at the twin, at the named chair, at nothing
    assert twin_parts(dataset, [0, 1, 2], far, located, 3.0)[2].tolist() == [True, False, False]
    near = [[[2.0, 0.0]]] * 3  # the pixels in view are the named chair itself: no twin to go to
    assert twin_parts(dataset, [0, 1, 2], near, located, 3.0)[2].tolist() == [False, False, False]
    no_chair = [_item("stand behind the brown chair", np.zeros((4, 4), dtype=np.uint8), depth)]
    assert twin_parts(no_chair, [0], far, located, 3.0)[2].tolist() == [False]  # nothing of the category in view


def test_summary_matches_a_count_by_hand():
    mask = np.array([True, True, False, True])
    located = np.array([True, False, True, True])
    hits = {
        "geo_acc@0.5": np.array([True, False, True, False]),
        "geo_acc@1.0": np.array([True, False, True, True]),
        "geo_acc@1.5": np.array([True, True, True, True]),
    }
    got = summary(mask, located, hits)
    assert got["count"] == 3
    assert got["located"] == pytest.approx(200 / 3)
    assert got["geo_acc@1.0"] == pytest.approx(200 / 3)
    assert got["geo_acc_mean"] == pytest.approx(100 * (1 + 2 + 3) / 9)
    assert summary(np.zeros(4, dtype=bool), located, hits) == {"count": 0}


def test_a_swap_is_same_category_when_only_the_colour_word_differs():
    def sample(instruction: str, swapped: str) -> dict:
        return {"instruction": instruction, "counterfactual": {"instruction": swapped}}

    dataset = [
        sample("go behind the red sofa", "go behind the blue sofa"),
        sample("go behind the red sofa", "go behind the red armchair"),  # another category, the same colour
        sample("stand left of the lamp", "stand left of the black table"),
        sample("walk between the lamp and the red sofa", "walk between the green lamp and the bed"),  # one object kept
        sample("walk between the red lamp and the sofa", "stand between the green lamp and the blue sofa"),
    ]
    assert swap_same_category(dataset, [0, 1, 2, 3, 4]).tolist() == [True, False, False, False, True]
    assert swap_same_category(dataset, [2, 0]).tolist() == [False, True]  # rows index the dataset


def test_swap_summary_counts_by_hand():
    mask = np.array([True, False, True, True])
    followed = np.array([True, True, False, False])
    moved = np.array([True, False, True, False])
    assert swap_summary(mask, followed, moved) == pytest.approx({"count": 3, "follows_swap": 100 / 3, "moved": 200 / 3})
    assert swap_summary(np.zeros(4, dtype=bool), followed, moved) == {"count": 0}

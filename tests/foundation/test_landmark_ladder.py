"""experiments/foundation/landmark_ladder.py: the reference's phrase, the bins, and a ladder worked by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from landmark_ladder import CHOICE_BINS, binned, draw, ladder, names_colour, region_coverage, rung

from beacon.data.construction import CATEGORY_NAMES
from beacon.geometry import BEVGrid
from beacon.metrics.navigation import THRESHOLDS, per_sample

GRID = BEVGrid(1.6, 0.2)  # G = 16, cells of 0.2 m


def test_the_phrase_names_a_colour_only_when_the_word_before_the_first_category_is_one():
    assert names_colour("stand behind the black chair")
    assert not names_colour("go behind the chair")
    assert not names_colour("walk between the lamp and the red table")  # the first reference is the lamp
    assert names_colour("go to the left of the red armchair")
    with pytest.raises(ValueError, match="no catalogue category"):
        names_colour("turn left and walk 2 meters")


def test_bins_split_at_their_lower_edges_and_the_last_is_open():
    values = np.array([1, 2, 3, 4, 6, 7, 12])
    bins = binned(values, CHOICE_BINS)
    assert [label for label, _ in bins] == ["1–3", "4–6", "≥ 7"]
    assert [mask.nonzero()[0].tolist() for _, mask in bins] == [[0, 1, 2], [3, 4], [5, 6]]
    assert [label for label, _ in binned(values, (0, 1, 50))] == ["0", "1–49", "≥ 50"]
    metres = binned(np.array([0.5, 2.0, 4.0]), (0.0, 2.0, 3.5), " m")
    assert [label for label, _ in metres] == ["0–2 m", "2–3.5 m", "≥ 3.5 m"]


def test_a_rung_is_the_bins_means_in_percent():
    mask = np.array([True, False, True])
    assert rung(mask, np.array([1.0, 0.0, 0.5]), np.array([0.25, 1.0, 0.25])) == {
        "count": 2,
        "model": 75.0,
        "chance": 25.0,
        "difference": 50.0,
    }
    assert rung(np.zeros(3, dtype=bool), np.zeros(3), np.zeros(3)) == {"count": 0}
    # the absent-reference figure over the bin's probed samples only
    probed = rung(mask, np.array([1.0, 0.0, 0.5]), np.array([0.25, 1.0, 0.25]), np.array([0.5, 1.0, np.nan]))
    assert probed["absent"] == 50.0 and probed["absent_count"] == 1


def test_region_coverage_is_the_supervised_share_of_the_geodesic_disc():
    corridor = np.zeros((GRID.size, GRID.size), dtype=bool)
    corridor[4] = True  # one row of cells: the 1 m disc about cell (4, 4) is its cells 0–9 (within 5 cells)
    region = np.zeros_like(corridor)
    region[4, :5] = True
    region[2, 2] = True  # off the map: not part of the disc
    sample = {"traversable": corridor, "target_xy": GRID.cell_to_xy(torch.tensor([4, 4])), "region_mask": region}
    assert region_coverage(sample, GRID) == 0.5
    assert region_coverage({**sample, "region_mask": corridor}, GRID) == 1.0
    assert region_coverage({**sample, "region_mask": np.zeros_like(corridor)}, GRID) == 0.0


def _item(instruction: str, chair_columns: int, target: torch.Tensor, region: bool) -> dict:
    """One view along the agent's +x axis, every pixel 2 m ahead; the first ``chair_columns`` columns show a chair;
    an open map, the supervised region all of it (``region``) or its target's cell alone."""
    category = np.zeros((4, 4), dtype=np.uint8)
    category[:, :chair_columns] = CATEGORY_NAMES.index("chair") + 1
    cam_to_agent = np.array([[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0, 0, 0, 1.0]])
    mask = np.full((GRID.size, GRID.size), region)
    mask[tuple(GRID.xy_to_cell(target).tolist())] = True
    return {
        "instruction": instruction,
        "traversable": np.ones((GRID.size, GRID.size), dtype=bool),
        "target_xy": target.numpy(),
        "region_mask": mask,
        "depth": np.full((1, 4, 4), 2.0, dtype=np.float32),
        "intrinsics": np.array([[[2.0, 0.0, 2.0], [0.0, 2.0, 2.0], [0.0, 0.0, 1.0]]], dtype=np.float32),
        "cam_to_agent": cam_to_agent[None].astype(np.float32),
        "category": category[None],
    }


def test_a_ladder_by_hand_puts_the_model_beside_the_chance_of_the_same_samples(tmp_path: Path):
    instructions = ["go behind the black chair", "stand behind the chair", "turn left", "go past the red chair"]
    target = torch.tensor([[0.5, 0.5], [0.5, -0.5], [0.0, 0.5], [-0.5, -0.5]])
    dataset = [
        _item(text, columns, xy, region)
        for text, columns, xy, region in zip(
            instructions, (2, 4, 0, 1), target, (True, False, True, False), strict=True
        )
    ]
    result = {
        "instruction": instructions,
        "family": ["landmark", "landmark", "ego", "landmark"],
        "relation": ["behind", "behind", "turn left", "past"],
        "target": target,
        "pred": torch.tensor([[0.5, 0.5], [-0.7, 0.7], [0.0, 0.5], [-0.5, -0.5]]),  # on the target, off, -, on
        "traversable": torch.ones(4, GRID.size, GRID.size, dtype=torch.bool),
        # sample 0: its target and one 1.4 m away; sample 1: four alternatives, one the target; sample 3: itself
        "alternatives": [
            [[0.5, 0.5], [-0.5, -0.5]],
            [[0.5, -0.5], [-0.7, 0.7], [-0.7, -0.7], [0.7, 0.7]],
            None,
            [[-0.5, -0.5]],
        ],
        "referred_xy": [[[2.0, 0.0]], [[2.0, 0.0]], None, [[-5.0, 0.0]]],
        # asked about an absent object: sample 0 stays on its target, sample 1 has no probe, sample 3 moves away
        "corrupted_pred": torch.tensor([[0.5, 0.5], [float("nan")] * 2, [float("nan")] * 2, [0.7, 0.7]]),
    }
    report = ladder(result, dataset, GRID, radius_m=3.0)

    def geo(point, k):  # one point of sample k, the mean over the GeoAcc thresholds, scored alone
        hits = per_sample(torch.tensor([point]), target[k : k + 1], result["traversable"][k : k + 1], GRID)
        return np.mean([float(hits[f"geo_acc@{t}"][0]) for t in THRESHOLDS])

    landmark = [0, 1, 3]
    model = [geo(result["pred"][k].tolist(), k) for k in landmark]
    chance = [np.mean([geo(a, k) for a in result["alternatives"][k]]) for k in landmark]
    assert model[0] == 1.0 and model[2] == 1.0 and chance[2] == 1.0  # on the target itself
    assert 0.0 < chance[0] < 1.0 and 0.0 < chance[1] < 1.0
    assert report["all"]["landmark"]["count"] == 3
    absent = [geo([0.5, 0.5], 0), geo([0.7, 0.7], 3)]
    assert absent[0] == 1.0 and absent[1] < 1.0
    assert report["all"]["landmark"]["absent_count"] == 2
    assert report["all"]["landmark"]["absent"] == pytest.approx(100 * np.mean(absent), abs=0.01)
    assert report["all"]["landmark"]["model"] == pytest.approx(100 * np.mean(model), abs=0.01)
    assert report["all"]["landmark"]["chance"] == pytest.approx(100 * np.mean(chance), abs=0.01)
    assert report["choices"]["1–3"]["count"] == 2 and report["choices"]["4–6"]["count"] == 1
    assert report["phrase"]["colour + category"]["count"] == 2 and report["phrase"]["category alone"]["count"] == 1
    assert report["phrase"]["category alone"]["model"] == pytest.approx(100 * model[1], abs=0.01)
    assert report["phrase"]["category alone"]["chance"] == pytest.approx(100 * chance[1], abs=0.01)
    # sample 3's chair lies 7 m from its named object: seen 0, a twin in view; samples 0 and 1 see theirs
    assert report["twin in view"]["one or more"]["count"] == 1 and report["seen"]["0 px"]["count"] == 1
    assert report["relation"]["past"] == {
        **{"count": 1, "model": 100.0, "chance": 100.0, "difference": 0.0},
        **{"absent": round(100 * absent[1], 2), "absent_count": 1},
    }
    # sample 0 is supervised on its whole disc, samples 1 and 3 on their target's cell alone
    assert report["region"]["≥ 0.8"]["count"] == 1 and report["region"]["0–0.15"]["count"] == 2
    picture = tmp_path / "ladder.png"
    draw(report, picture, "by hand")
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_region_coverage_by_family_summarises_each_familys_shares():
    from region_coverage import by_family

    corridor = np.zeros((GRID.size, GRID.size), dtype=bool)
    corridor[4] = True  # the disc about cell (4, 4): the row's cells 0–9
    target = GRID.cell_to_xy(torch.tensor([4, 4]))

    def sample(family: str, covered: int) -> dict:
        region = np.zeros_like(corridor)
        region[4, :covered] = True
        return {"family": family, "traversable": corridor, "target_xy": target, "region_mask": region}

    report = by_family([sample("ego", 10), sample("ego", 5), sample("ego", 1), sample("landmark", 0)], GRID)
    assert report["ego"]["count"] == 3 and report["ego"]["median"] == 0.5
    assert report["ego"]["under_15"] == round(1 / 3, 3)  # 0.1 of the disc
    assert report["ego"]["p10"] == round(float(np.percentile([1.0, 0.5, 0.1], 10)), 3)
    assert report["landmark"] == {"count": 1, "median": 0.0, "p10": 0.0, "under_15": 1.0}

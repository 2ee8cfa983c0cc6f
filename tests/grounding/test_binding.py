"""experiments/grounding/binding.py: the synthetic boxes, their target regions, and a short run's scores."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from tests import processes

BINDING = Path(__file__).resolve().parents[2] / "experiments" / "grounding" / "binding.py"


def test_each_sample_holds_distinct_boxes_and_the_region_is_the_named_box_moved_forward() -> None:
    from binding import draw

    for offset in (0, 5):
        features, named, _, _, region, boxes = draw(64, 8, 4, offset, torch.Generator().manual_seed(3))
        for n in range(64):
            present = [k for k in range(8) if features[n, k].any()]
            assert len(present) == 4 and int(named[n]) in present
            cells = features[n, named[n]] > 0
            expected = torch.zeros_like(cells)  # the named box's cells, `offset` rows (cells along +x) further
            for i, j in cells.nonzero().tolist():
                expected[i + offset, j] = True  # boxes are placed so that the moved box stays on the grid
            assert torch.equal(region[n], expected)
            assert torch.equal(boxes[n], features[n].sum(0) > 0)


def test_a_short_run_scores_the_held_out_set_before_and_after_training(tmp_path) -> None:
    out = tmp_path / "binding.json"
    command = [sys.executable, str(BINDING), "--steps", "2", "--held-out", "16", "--out", str(out)]
    assert processes.run(command).returncode == 0
    history = json.loads(out.read_text())["history"]
    assert [h["step"] for h in history] == [0, 1, 2]
    assert all(0.0 <= h["hit"] <= 100.0 and 0.0 <= h["hit"] + h.get("other_box", 0.0) <= 100.0 for h in history)
    refused = processes.run([sys.executable, str(BINDING), "--objects", "9"])
    assert refused.returncode == 2 and "--objects must be between 1 and --categories" in refused.stderr


def test_behind_moves_the_named_box_away_from_the_agent_at_the_centre_by_the_offset() -> None:
    from binding import GRID, draw

    features, named, _, _, region, _ = draw(64, 8, 4, 5, torch.Generator().manual_seed(4), relation="behind")
    centre = (GRID.size - 1) / 2
    for n in range(64):
        cells = (features[n, named[n]] > 0).nonzero().float()
        moved = region[n].nonzero().float()
        assert len(moved) == len(cells)  # the whole box, still on the grid
        move = moved.mean(0) - cells.mean(0)
        bearing = cells.mean(0) - centre
        assert abs(move.norm().item() - 5.0) <= 0.75  # 5 cells, rounded to whole cells per axis
        assert torch.dot(move, bearing) / (move.norm() * bearing.norm()) > 0.95  # along the bearing, outwards


def test_with_colours_the_named_box_has_a_twin_of_its_category_in_another_colour() -> None:
    from binding import draw

    features, named, hue, _, region, boxes = draw(64, 8, 4, 0, torch.Generator().manual_seed(5), colours=6)
    assert features.shape[1] == 8 + 6
    for n in range(64):
        category, colour = features[n, named[n]] > 0, features[n, 8 + hue[n]] > 0
        assert torch.equal(region[n], region[n] & category & colour) and region[n].any()  # the named box itself
        twins = [c for c in range(6) if c != hue[n] and ((features[n, 8 + c] > 0) & category).any()]
        assert twins  # the same category in another colour: the category alone does not tell them apart
        assert torch.equal(boxes[n], features[n, :8].sum(0) > 0)


def test_the_phrase_names_the_colour_then_the_category_and_ends_on_nav() -> None:
    from binding import NAV_WORD, phrase_ids

    named, hue = torch.tensor([0, 7]), torch.tensor([5, 2])
    # go, to, the (0, 1, 2), then the colour (NAV_WORD + 1 + hue), the category (after the 6 colours), [NAV]
    expected = torch.tensor([[0, 1, 2, 9, 10, 3], [0, 1, 2, 6, 17, 3]])
    assert NAV_WORD == 3 and torch.equal(phrase_ids(named, hue, colours=6), expected)
    assert torch.equal(phrase_ids(named, hue, colours=0), torch.tensor([[0, 1, 2, 4, 3], [0, 1, 2, 11, 3]]))


def test_with_the_text_encoder_the_heatmap_depends_on_the_words_alone_beside_the_features() -> None:
    from binding import Binder, draw

    torch.manual_seed(0)
    model = Binder("convfuser", 8, colours=6, text="encoder").eval()
    features, named, hue, said, _, _ = draw(2, 8, 4, 0, torch.Generator().manual_seed(6), colours=6)
    same = features[:1].expand(2, -1, -1, -1)
    with torch.no_grad():
        twice = model(same, named[:1].expand(2), hue[:1].expand(2), said[:1].expand(2))
        other = model(same[:1], (named[:1] + 1) % 8, hue[:1], said[:1])
    assert twice.shape == (2, 64, 64) and torch.equal(twice[0], twice[1])  # a function of the inputs
    assert not torch.allclose(twice[:1], other)  # another category word, another heatmap


def test_any_relation_moves_the_box_by_the_offset_along_the_bearing_turned_by_the_said_word() -> None:
    from binding import GRID, RELATION_WORDS, draw

    features, named, _, said, region, _ = draw(128, 8, 4, 5, torch.Generator().manual_seed(7), relation="any")
    assert set(said.tolist()) == set(range(len(RELATION_WORDS)))  # every word drawn
    centre = (GRID.size - 1) / 2
    for n in range(128):
        cells = (features[n, named[n]] > 0).nonzero().float()
        moved = region[n].nonzero().float()
        assert len(moved) == len(cells)
        move, bearing = moved.mean(0) - cells.mean(0), cells.mean(0) - centre
        along = torch.dot(move, bearing) / bearing.norm()  # away from the agent
        across = (bearing[0] * move[1] - bearing[1] * move[0]) / bearing.norm()  # counter-clockwise: the agent's left
        expected = {"behind": (5, 0), "in front of": (-5, 0), "left of": (0, 5), "right of": (0, -5)}
        assert (along.item(), across.item()) == pytest.approx(expected[RELATION_WORDS[said[n]]], abs=0.8)


def test_the_relation_word_takes_the_place_of_to_after_the_category_words() -> None:
    from binding import phrase_ids

    ids = phrase_ids(torch.tensor([7]), torch.tensor([2]), colours=6, said=torch.tensor([3]), categories=8)
    # go (0), the relation word (after NAV 3, 6 colours and 8 categories: 18 + 3), the (2), colour, category, [NAV]
    assert torch.equal(ids, torch.tensor([[0, 21, 2, 6, 17, 3]]))


def test_widths_set_the_paper_decoders_fused_and_nav_channels_and_are_refused_for_other_fusions(tmp_path) -> None:
    from binding import Binder, fusion_options

    model = Binder("convfuser", 8, **fusion_options(False, [128, 64]))
    assert model.fusion.fuser[0].out_channels == 128 and model.fusion.decoder[-1].in_channels == 128
    assert model.fusion.fuser[0].in_channels == 32 + 64  # the stem's 32 BEV channels beside a 64-channel NAV map
    default = Binder("convfuser", 8, **fusion_options(False, None))
    assert default.fusion.fuser[0].out_channels == 64 and default.fusion.fuser[0].in_channels == 32 + 32
    command = [sys.executable, str(BINDING), "--widths", "96", "48", "--steps", "1", "--held-out", "8"]
    assert processes.run([*command, "--out", str(tmp_path / "wide.json")]).returncode == 0
    refused = processes.run([sys.executable, str(BINDING), "--fusion", "referent", "--widths", "96", "48"])
    assert refused.returncode == 2 and "--widths needs --fusion convfuser" in refused.stderr

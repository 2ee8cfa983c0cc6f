"""experiments/foundation/colour_probe.py: the named object's cell and the linear probe, on hand-made features."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from colour_probe import named_cell, probe


def test_named_cell_is_the_nearest_centre_and_none_outside_the_grid():
    # a 2 × 2 working grid of 1 m cells, row-major
    centres = torch.tensor([[0.5, 0.5], [0.5, -0.5], [-0.5, 0.5], [-0.5, -0.5]])
    assert named_cell(centres, [0.4, -0.7]) == 1
    assert named_cell(centres, [-0.9, 0.1]) == 2
    assert named_cell(centres, [5.0, 0.0]) is None


def test_probe_reads_a_linearly_coded_label_and_falls_to_the_common_share_on_noise():
    generator = torch.Generator().manual_seed(0)
    names = ["red", "blue", "green"]

    def labelled(count: int, informative: bool):
        labels = [names[k % 3] if k % 2 else "red" for k in range(count)]  # "red" the most common: 2/3
        x = torch.randn(count, 8, generator=generator)
        if informative:
            x[:, :3] += 4.0 * torch.nn.functional.one_hot(torch.tensor([names.index(n) for n in labels]), 3)
        return x, labels

    train_x, train_y = labelled(300, True)
    val_x, val_y = labelled(150, True)
    got = probe(train_x, train_y, val_x, val_y)
    assert got["count"] == 150
    assert got["most_common"] == pytest.approx(100 * val_y.count("red") / 150)
    assert got["accuracy"] >= 95.0
    noise_x, _ = labelled(300, False)
    noise_val, _ = labelled(150, False)
    assert probe(noise_x, train_y, noise_val, val_y)["accuracy"] <= got["most_common"] + 10.0


def test_probe_counts_the_val_labels_training_never_showed_and_scores_them_wrong():
    train_x = torch.tensor([[0.0], [0.1], [5.0], [5.1]])
    val_x = torch.tensor([[0.05], [5.05], [5.0]])
    got = probe(train_x, ["red", "red", "blue", "blue"], val_x, ["red", "blue", "pink"])
    assert got["unseen_in_training"] == 1
    assert got["accuracy"] == pytest.approx(200 / 3)

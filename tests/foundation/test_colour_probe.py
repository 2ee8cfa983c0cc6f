"""experiments/foundation/colour_probe.py: the named object's cell, the lifted encoder tap and the linear probe, on
hand-made features."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from colour_probe import lifted_encoder_features, named_cell, object_pixels_at_cell, probe

from beacon.data.construction import CATEGORY_NAMES
from beacon.geometry import BEVGrid
from beacon.models.image_branch.lift import lift_to_bev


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
    got = probe(train_x, train_y, val_x, val_y, np.ones(150, dtype=bool))
    assert got["count"] == 150
    assert got["accuracy_shown"] == pytest.approx(got["accuracy"])
    assert got["most_common"] == pytest.approx(100 * val_y.count("red") / 150)
    assert got["accuracy"] >= 95.0
    noise_x, _ = labelled(300, False)
    noise_val, _ = labelled(150, False)
    assert probe(noise_x, train_y, noise_val, val_y, np.ones(150, dtype=bool))["accuracy"] <= got["most_common"] + 10.0


def test_probe_counts_the_val_labels_training_never_showed_and_scores_them_wrong():
    train_x = torch.tensor([[0.0], [0.1], [5.0], [5.1]])
    val_x = torch.tensor([[0.05], [5.05], [5.0]])
    got = probe(train_x, ["red", "red", "blue", "blue"], val_x, ["red", "blue", "pink"], np.array([False, True, True]))
    assert got["unseen_in_training"] == 1
    assert got["accuracy"] == pytest.approx(200 / 3)
    assert (got["shown_count"], got["accuracy_shown"]) == (2, pytest.approx(50.0))


class IdentityProjectionBranch(nn.Module):
    """An image branch of the timm kind's shape: fixed per-view features, a 1×1 projection (the identity here), then
    lifted, so that its output is its lifted encoder features."""

    def __init__(self, features: torch.Tensor) -> None:
        super().__init__()
        self.grid, self.z_range, self.features = BEVGrid(6.4, 0.2), (-0.1, 2.0), features
        channels = features.shape[1]
        self.project = nn.Conv2d(channels, channels, 1, bias=False)
        with torch.no_grad():
            self.project.weight.copy_(torch.eye(channels)[:, :, None, None])

    def forward(self, rgb, depth, intrinsics, cam_to_agent):
        return lift_to_bev(self.project(self.features), depth, intrinsics, cam_to_agent, self.grid, self.z_range)


def test_the_lifted_encoder_tap_is_the_projections_input_lifted_with_the_views_geometry():
    generator = torch.Generator().manual_seed(1)
    batch, views, size = 2, 4, 8
    features = torch.randn(batch * views, 5, size // 2, size // 2, generator=generator)
    depth = 1.0 + 3.0 * torch.rand(batch, views, size, size, generator=generator)
    intrinsics = torch.tensor([[4.0, 0.0, 4.0], [0.0, 4.0, 4.0], [0.0, 0.0, 1.0]]).expand(batch, views, 3, 3)
    cam_to_agent = torch.eye(4).expand(batch, views, 4, 4).clone()
    cam_to_agent[..., :3, :3] = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # x fwd, z up
    cam_to_agent[..., 2, 3] = 1.0
    branch = IdentityProjectionBranch(features)
    seen: dict[str, torch.Tensor] = {}
    hooks = lifted_encoder_features(branch, seen)
    out = branch(torch.zeros(batch, views, 3, size, size), depth, intrinsics, cam_to_agent)
    for hook in hooks:
        hook.remove()
    assert out.abs().sum() > 0
    torch.testing.assert_close(seen["encoder"], out)
    above: dict[str, torch.Tensor] = {}
    hooks = lifted_encoder_features(branch, above, z_range=(5.0, 6.0))  # every point lies below 5 m: none kept
    branch(torch.zeros(batch, views, 3, size, size), depth, intrinsics, cam_to_agent)
    for hook in hooks:
        hook.remove()
    assert above["encoder"].abs().sum() == 0


def test_object_pixels_at_cell_counts_the_named_objects_kept_pixels_in_its_cell_and_the_3x3_around() -> None:
    # one 4 × 4 view looking along agent x from 1 m up, every pixel at depth 2.1 m: column u lands at
    # y = -(u - 1.5) / 4 · 2.1 = 0.79, 0.26, -0.26, -0.79 (working cells j = 14, 15, 16, 17 of 0.4 m), row v at
    # height z = 1 - (v - 1.5) / 4 · 2.1 = 1.79, 1.26, 0.74, 0.21; all at x = 2.1 (i = 10), as is the centre (2.1, 0.1)
    cam_to_agent = np.eye(4, dtype=np.float32)
    cam_to_agent[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]
    cam_to_agent[2, 3] = 1.0
    category = np.full((1, 4, 4), CATEGORY_NAMES.index("sofa") + 1, dtype=np.int64)
    category[0, 0, 1] = CATEGORY_NAMES.index("chair") + 1  # one pixel of the centre column shows another category
    item = {
        "depth": np.full((1, 4, 4), 2.1, dtype=np.float32),
        "intrinsics": np.array([[[4.0, 0, 2.0], [0, 4.0, 2.0], [0, 0, 1]]], dtype=np.float32),
        "cam_to_agent": cam_to_agent[None],
        "category": category,
        "instruction": "go behind the red sofa",
    }
    working = BEVGrid(6.4, 0.4)
    # heights 0.5 … 2 keep rows 0–2: the centre column's 3 pixels but the chair's; columns 0–2 around it
    assert object_pixels_at_cell([item], [[2.1, 0.1]], working, (0.5, 2.0), 1.0) == ([15], [2], [8])
    assert object_pixels_at_cell([item], [[2.1, 0.1]], working, (-0.1, 2.0), 1.0) == ([15], [3], [11])
    assert object_pixels_at_cell([item], [[2.1, 0.1]], working, (-0.1, 2.0), 0.5) == ([7], [3], [7])  # |Δy| > 0.5 drop

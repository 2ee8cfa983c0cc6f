"""Dense labels worked by hand on a small observation; the linear probe on features with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from beacon.foundation.image_encoder import block_labels, linear_probe
from beacon.foundation.labels import CATEGORY_LABELS, COLOUR_LABELS, IGNORE, dense_labels
from beacon.sim.protocol import Observation


def _observation(instance: np.ndarray) -> Observation:
    views, height, width = instance.shape
    return Observation(
        rgb=np.zeros((views, height, width, 3), np.uint8),
        depth=np.ones((views, height, width), np.float32),
        intrinsics=np.tile(np.eye(3), (views, 1, 1)),
        cam_to_agent=np.tile(np.eye(4), (views, 1, 1)),
        instance=instance,
        instance_classes={0: "wall", 5: "furniture", 6: "furniture", 90: "floor", 91: "ceiling", 7: "pedestrian"},
        instance_categories={5: "chair", 6: "sofa"},
    )


def test_dense_labels_by_hand() -> None:
    instance = np.array([[[0, 5, 6], [90, 91, -1], [7, 5, 0]]], dtype=np.int32)  # one 3 × 3 view
    category, colour = dense_labels(_observation(instance), {5: "red", 6: "black"})
    c, k = CATEGORY_LABELS.index, COLOUR_LABELS.index
    assert category.tolist() == [
        [
            [c("wall"), c("chair"), c("sofa")],
            [c("floor"), c("ceiling"), IGNORE],
            [c("pedestrian"), c("chair"), c("wall")],
        ]
    ]
    assert colour.tolist() == [[[0, k("red"), k("black")], [0, 0, IGNORE], [0, k("red"), 0]]]
    assert category.dtype == colour.dtype == np.int8


def test_dense_labels_need_an_instance_map() -> None:
    observation = _observation(np.zeros((1, 2, 2), np.int32))
    observation.instance = None
    with pytest.raises(ValueError, match="instance map"):
        dense_labels(observation, {})


def test_block_labels_take_each_block_centre() -> None:
    labels = torch.arange(64).reshape(1, 8, 8)
    assert block_labels(labels, 4).tolist() == [[[18, 22], [50, 54]]]  # rows/cols 2 and 6


def test_the_linear_probe_reads_a_linear_code_and_not_noise() -> None:
    """Features that hold the class as a one-hot code (plus noise) are read at 100%; pure noise at chance."""
    generator = torch.Generator().manual_seed(0)

    def labelled(n: int, informative: bool) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        category = torch.randint(0, len(CATEGORY_LABELS), (n,), generator=generator)
        colour = torch.randint(0, len(COLOUR_LABELS), (n,), generator=generator)
        noise = torch.randn(n, 40, generator=generator) * 0.1
        code = torch.cat([torch.eye(len(CATEGORY_LABELS))[category], torch.eye(len(COLOUR_LABELS))[colour]], 1)
        return torch.cat([code if informative else torch.zeros_like(code), noise], 1), {
            "category": category,
            "colour": colour,
        }

    good = linear_probe(labelled(3000, True), labelled(1000, True), steps=200)
    assert good["category"]["accuracy"] == 100.0 and good["colour"]["accuracy"] == 100.0
    assert good["colour"]["furniture_accuracy"] == 100.0
    chance = linear_probe(labelled(3000, False), labelled(1000, False), steps=200)
    assert chance["category"]["accuracy"] < 2 * 100.0 / len(CATEGORY_LABELS)
    assert good["train_pixels"] == 3000 and good["test_pixels"] == 1000

"""Dense labels worked by hand on a small observation; the linear probe on features with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from beacon.foundation.image_encoder import (
    ImageEncoderPretraining,
    block_labels,
    class_balance_weights,
    linear_probe,
)
from beacon.foundation.labels import CATEGORY_LABELS, COLOUR_LABELS, IGNORE, STRUCTURE, dense_labels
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


def test_class_balance_weights_by_hand() -> None:
    """Labels 0, 0, 0, 1 (and one ignored): shares 3/4, 1/4, 0. Power 1 gives 4/3 and 4 before scaling, 2/3 and 2
    after (mean over the four labelled entries 1), so each class weighs 2 in total; power 0 gives plain ones."""
    labels = torch.tensor([[0, 0], [0, 1], [IGNORE, IGNORE]])
    assert class_balance_weights(labels, 3, 1.0).tolist() == pytest.approx([2 / 3, 2.0, 0.0])
    assert class_balance_weights(labels, 3, 0.0).tolist() == pytest.approx([1.0, 1.0, 0.0])
    half = class_balance_weights(labels, 3, 0.5)
    assert half[1] / half[0] == pytest.approx(3**0.5)  # (1/4)^-0.5 / (3/4)^-0.5
    with pytest.raises(ValueError, match="power must be >= 0"):
        class_balance_weights(labels, 3, -1.0)


def test_the_weighted_category_loss_against_a_loop() -> None:
    """The category term with per-class weights is sum_i w[y_i] · −log p_i(y_i) / sum_i w[y_i] over the labelled
    feature pixels (ignored ones out), computed pixel by pixel from the same head's logits."""
    torch.manual_seed(0)
    weights = torch.rand(len(CATEGORY_LABELS)) + 0.1
    module = ImageEncoderPretraining(
        {"model_name": "test_resnet.r160_in1k", "out_indices": [1, 2], "channels": 8}, {}, category_weights=weights
    ).eval()
    rgb = torch.randint(0, 256, (2, 3, 32, 32), dtype=torch.uint8)
    category = torch.randint(0, len(CATEGORY_LABELS), (2, 32, 32))
    category[0, :16] = IGNORE
    batch = {"rgb": rgb, "category": category, "colour": torch.zeros_like(category)}
    with torch.no_grad():
        got = module.losses(batch)["category_loss"]
        logits = module.heads["category"](module.encoder(rgb.float() / 255))
    target = block_labels(category, module.encoder.stride)
    numerator, denominator = 0.0, 0.0
    for n, i, j in np.ndindex(*target.shape):
        label = int(target[n, i, j])
        if label == IGNORE:
            continue
        numerator += float(weights[label] * -torch.log_softmax(logits[n, :, i, j], 0)[label])
        denominator += float(weights[label])
    assert float(got) == pytest.approx(numerator / denominator, rel=1e-5)
    with pytest.raises(ValueError, match="category_weights must have shape"):
        ImageEncoderPretraining(module.hparams["encoder"], {}, category_weights=torch.ones(3))


def test_the_probe_scores_furniture_pixels_on_their_own() -> None:
    """Features that code the category of structure pixels only: per pixel high, on furniture pixels at chance."""
    generator = torch.Generator().manual_seed(1)

    def labelled(n: int) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        category = torch.randint(0, len(CATEGORY_LABELS), (n,), generator=generator)
        structure = category < len(STRUCTURE)
        code = torch.eye(len(CATEGORY_LABELS))[category] * structure[:, None]
        colour = torch.where(structure, 0, torch.randint(1, len(COLOUR_LABELS), (n,), generator=generator))
        noise = torch.randn(n, 10, generator=generator) * 0.1
        return torch.cat([code, torch.eye(len(COLOUR_LABELS))[colour], noise], 1), {
            "category": category,
            "colour": colour,
        }

    result = linear_probe(labelled(4000), labelled(2000), steps=200)
    furniture_classes = len(CATEGORY_LABELS) - len(STRUCTURE)
    assert result["category"]["furniture_accuracy"] < 3 * 100.0 / furniture_classes
    assert result["colour"]["furniture_accuracy"] == 100.0

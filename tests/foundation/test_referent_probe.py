"""experiments/foundation/referent_probe.py: the named object's labels and the probe's reading of them."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from referent_probe import CATEGORY_NAMES, COLOUR_NAMES, accuracy, most_common, referent_labels


def test_the_labels_are_the_first_named_category_and_the_colour_word_before_it() -> None:
    assert referent_labels("go behind the black chair") == (CATEGORY_NAMES.index("chair"), COLOUR_NAMES.index("black"))
    between = referent_labels("stop between the red sofa and the white lamp")
    assert between == (CATEGORY_NAMES.index("sofa"), COLOUR_NAMES.index("red"))
    assert referent_labels("walk to the left of the armchair") == (CATEGORY_NAMES.index("armchair"), 0)
    with pytest.raises(ValueError, match="no catalogue category"):
        referent_labels("turn left and walk 2 meters")


def test_the_probe_reads_a_label_the_features_carry_and_not_one_they_do_not() -> None:
    generator = torch.Generator().manual_seed(0)
    train_y, test_y = torch.randint(0, 6, (600,), generator=generator), torch.randint(0, 6, (300,), generator=generator)

    def features(labels: torch.Tensor) -> torch.Tensor:
        return torch.randn(len(labels), 16, generator=generator) + 5.0 * torch.nn.functional.one_hot(labels, 16)

    assert accuracy(features(train_y), train_y, features(test_y), test_y, 6) > 99.0
    blind = accuracy(
        torch.randn(600, 16, generator=generator), train_y, torch.randn(300, 16, generator=generator), test_y, 6
    )
    assert blind < 30.0  # chance is 1 in 6
    assert most_common(torch.tensor([2, 2, 0, 1])) == 50.0

"""experiments/foundation/referent_probe.py: the probe's reading of a label (its labels are tested in
tests/models/test_referent_namer.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from referent_probe import accuracy, most_common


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

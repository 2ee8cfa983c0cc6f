"""The referent diagnostic in every evaluation: how often a fusion that locates referents finds the named object."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch

from beacon.data import open_split
from beacon.metrics.evaluation import evaluate
from beacon.models.kinds import Referent

OFFSET_M = torch.tensor([0.0, 0.8])  # inside the 1 m radius
FAR_M = torch.tensor([0.0, 1.3])  # outside it


class _Locator(torch.nn.Module):
    """Predicts the target; locates slot 0 at the first referred object moved by ``shift`` (landmark samples) or at
    the origin (the others), as a two-cell distribution whose cells are exactly those points."""

    def __init__(self, shift: torch.Tensor) -> None:
        super().__init__()
        self.shift = shift

    def forward(self, batch):
        points = [
            torch.tensor(xy[0], dtype=torch.float32) + self.shift if xy else torch.zeros(2)
            for xy in batch["referred_xy"]
        ]
        cells = torch.cat([torch.stack(points), torch.zeros(1, 2)])  # (B + 1, 2)
        log_p = torch.full((len(points), 1, len(cells)), -30.0)
        for b in range(len(points)):
            log_p[b, 0, b] = 0.0
        head = SimpleNamespace(logits=None, referent=Referent(log_p, cells))
        return SimpleNamespace(xy=batch["target_xy"].float(), head=head)

    def predict_xy(self, output):
        return output.xy


@pytest.mark.parametrize("shift, located", [(OFFSET_M, 100.0), (FAR_M, 0.0)])
def test_located_counts_the_first_slot_within_a_metre_of_the_named_object(tiny_dataset, tmp_path, shift, located):
    dataset = open_split(tiny_dataset, "val")
    metrics, _ = evaluate(_Locator(shift), dataset, tmp_path, {})
    expected = sum(1 for i in range(len(dataset)) if dataset[i]["referred_xy"])
    assert metrics["referent"] == {"count": expected, "radius_m": 1.0, "located": located} and expected > 0
    assert "the fusion locates the named object within 1 m" in (tmp_path / "eval" / "table.md").read_text()


def test_a_fusion_without_a_referent_reports_none(tiny_dataset, tmp_path) -> None:
    class _Plain(_Locator):
        def forward(self, batch):
            output = super().forward(batch)
            output.head.referent = None
            return output

    metrics, _ = evaluate(_Plain(OFFSET_M), open_split(tiny_dataset, "val"), tmp_path, {})
    assert "referent" not in metrics

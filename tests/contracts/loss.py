"""Contract of ``loss``: a finite scalar that is lower for a better prediction, with gradient; wrong output kinds
are refused with a message naming the right loss."""

from __future__ import annotations

import pytest
import torch

from beacon.models.kinds import HeadOutput, VLMOutput
from tests.contracts.context import GRID

KIND = "loss"


def check(component) -> None:
    region = torch.zeros(2, GRID.size, GRID.size, dtype=torch.bool)
    region[:, 10:13, 20:23] = True
    batch = {"region_mask": region, "target_xy": torch.tensor([[1.0, -0.5], [2.0, 0.3]])}
    if component.requires == "heatmap":
        good = HeadOutput("heatmap", logits=torch.where(region, 5.0, -5.0).requires_grad_(True))
        bad = HeadOutput("heatmap", logits=torch.where(region, -5.0, 5.0))
        wrong = HeadOutput("point", xy=torch.zeros(2, 2))
    elif component.requires == "point":
        good = HeadOutput("point", xy=(batch["target_xy"] + 0.01).requires_grad_(True))
        bad = HeadOutput("point", xy=batch["target_xy"] + 3.0)
        wrong = HeadOutput("heatmap", logits=torch.zeros(2, GRID.size, GRID.size))
    else:  # language modelling: logits at t predict labels at t + 1
        labels = torch.tensor([[-100, -100, 4, 6], [-100, 3, 5, -100]])
        hit = torch.full((2, 4, 8), -4.0)
        for b, t in ((0, 1), (0, 2), (1, 0), (1, 1)):
            hit[b, t, labels[b, t + 1]] = 4.0
        good = VLMOutput(torch.zeros(2, 1), torch.zeros(2, 4, 1), torch.ones(2, 4), hit.requires_grad_(True), labels)
        bad = VLMOutput(torch.zeros(2, 1), torch.zeros(2, 4, 1), torch.ones(2, 4), -hit.detach(), labels)
        wrong = VLMOutput(torch.zeros(2, 1), torch.zeros(2, 4, 1), torch.ones(2, 4))
    value = component(good, batch)
    assert value.dim() == 0 and torch.isfinite(value)
    if component.requires in ("heatmap", "point"):  # a Stage-2 loss: its terms, one by one, sum to it
        terms = component.terms(good, batch)
        assert terms and all(term.dim() == 0 for term in terms.values())
        torch.testing.assert_close(sum(terms.values()), value)
    assert value < component(bad, batch), "a better prediction must have a lower loss"
    value.backward()
    with pytest.raises(ValueError, match="needs"):
        component(wrong, batch)

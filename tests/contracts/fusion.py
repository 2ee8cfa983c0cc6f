"""Contract of ``fusion``: (F_BEV, F_NAV, hidden, mask) -> one logit per cell (B, G, G), differentiable — or a
``FusionOutput`` holding them, whose referent (if any) is R log-distributions over its cells, each summing to 1."""

from __future__ import annotations

import torch

from beacon.models.kinds import FusionOutput
from tests.contracts.context import BEV_CHANNELS, GRID, NAV_DIM

KIND = "fusion"


def check(component) -> None:
    bev = torch.randn(2, BEV_CHANNELS, GRID.size, GRID.size, requires_grad=True)
    nav = torch.randn(2, NAV_DIM, requires_grad=True)
    hidden = torch.randn(2, 7, NAV_DIM)
    mask = torch.tensor([[1, 1, 1, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1, 1]], dtype=torch.bool)
    logits = component(bev, nav, hidden, mask)
    if isinstance(logits, FusionOutput):
        referent, logits = logits.referent, logits.logits
        if referent is not None:
            cells = referent.cells.shape[0]
            assert referent.log_p.shape[0] == 2 and referent.log_p.shape[2] == cells and referent.cells.shape[1] == 2
            assert torch.allclose(referent.log_p.exp().sum(-1), torch.ones(referent.log_p.shape[:2]), atol=1e-5)
    assert logits.shape == (2, GRID.size, GRID.size) and logits.dtype == torch.float32
    logits.sum().backward()
    assert bev.grad.abs().sum() > 0 and nav.grad.abs().sum() > 0, "both inputs must reach the logits"
    assert all(p.grad is not None for p in component.parameters() if p.requires_grad)

"""Contract of ``head``: HeadOutput of the declared kind, predict_xy (B, 2) inside the grid for heatmaps,
gradients reach the head (and F_BEV when it is used)."""

from __future__ import annotations

import torch

from tests.contracts.context import BEV_CHANNELS, GRID, NAV_DIM

KIND = "head"


def check(component) -> None:
    nav = torch.randn(3, NAV_DIM, requires_grad=True)
    hidden = torch.randn(3, 5, NAV_DIM)
    mask = torch.ones(3, 5, dtype=torch.bool)
    bev = torch.randn(3, BEV_CHANNELS, GRID.size, GRID.size, requires_grad=True) if component.uses_bev else None
    output = component(nav, hidden, mask, bev)
    assert output.kind == component.output
    xy = component.predict_xy(output)
    assert xy.shape == (3, 2)
    if component.output == "heatmap":
        assert output.logits.shape == (3, GRID.size, GRID.size)
        assert GRID.in_bounds(xy).all(), "an argmax cell centre always lies inside the grid"
        total = output.logits.sum()
        # The argmax cell's centre, recomputed by hand from the flat index.
        flat = int(output.logits[0].flatten().argmax())
        i, j = divmod(flat, GRID.size)
        expected = [GRID.extent_m - (i + 0.5) * GRID.cell_m, GRID.extent_m - (j + 0.5) * GRID.cell_m]
        assert torch.allclose(xy[0], torch.tensor(expected), atol=1e-5)
    else:
        assert output.xy.shape == (3, 2)
        total = output.xy.sum()
    total.backward()
    assert nav.grad.abs().sum() > 0
    if bev is not None:
        assert bev.grad.abs().sum() > 0, "a head that uses F_BEV must pass gradient to it"
    assert all(p.grad is not None for p in component.parameters() if p.requires_grad)

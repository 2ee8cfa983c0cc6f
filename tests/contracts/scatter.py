"""Contract of the ``scatter`` kind: (N, C), (N,) -> (dim_size, C), empty segments 0, differentiable."""

from __future__ import annotations

import torch

from beacon.geometry.scatter import REDUCTIONS, ScatterBackend

KIND = "scatter"


def check(component: ScatterBackend) -> None:
    assert isinstance(component, ScatterBackend)
    src = torch.randn(40, 3, dtype=torch.float64, requires_grad=True)
    index = torch.randint(0, 6, (40,))
    index[index == 5] = 4  # segment 5 stays empty
    for reduce in REDUCTIONS:
        out = component.scatter(src, index, 7, reduce)
        assert out.shape == (7, 3) and out.dtype == src.dtype
        assert torch.equal(out[5:], torch.zeros(2, 3, dtype=src.dtype)), f"{reduce}: empty segments must be 0"
        (grad,) = torch.autograd.grad(out.sum(), src)
        assert torch.isfinite(grad).all() and grad.abs().sum() > 0, f"{reduce}: no gradient reached src"

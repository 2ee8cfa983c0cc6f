"""Scatter backends against a naive loop, and against each other."""

from __future__ import annotations

import pytest
import torch

from beacon.geometry.scatter import REDUCTIONS, get_backend, scatter, torch_scatter_available

needs_torch_scatter = pytest.mark.skipif(not torch_scatter_available(), reason="torch-scatter not installed")


def naive_scatter(src: torch.Tensor, index: torch.Tensor, dim_size: int, reduce: str) -> torch.Tensor:
    out = torch.zeros(dim_size, src.shape[1], dtype=src.dtype)
    for segment in range(dim_size):
        rows = [src[n] for n in range(len(index)) if int(index[n]) == segment]
        if not rows:
            continue
        stacked = torch.stack(rows)
        out[segment] = {"sum": stacked.sum(0), "mean": stacked.mean(0), "max": stacked.max(0).values}[reduce]
    return out


@pytest.mark.parametrize("reduce", REDUCTIONS)
def test_torch_backend_matches_naive_loop(reduce: str) -> None:
    src = torch.randn(60, 4, dtype=torch.float64)
    index = torch.randint(0, 9, (60,))
    expected = naive_scatter(src, index, 11, reduce)  # segments 9 and 10 stay empty
    assert torch.allclose(scatter(src, index, 11, reduce, backend="torch"), expected)


def test_negative_values_with_max_are_kept() -> None:
    src = torch.tensor([[-3.0], [-1.0], [-2.0]])
    out = scatter(src, torch.tensor([0, 0, 1]), 3, "max")
    assert out[:, 0].tolist() == [-1.0, -2.0, 0.0]  # a max of negatives stays negative; empty is 0


def test_bad_arguments_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="reduce must be one of"):
        scatter(torch.ones(2, 1), torch.zeros(2, dtype=torch.long), 1, "min")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"src \(N, C\)"):
        scatter(torch.ones(3), torch.zeros(3, dtype=torch.long), 1)


def test_unknown_backend_lists_the_available_ones() -> None:
    with pytest.raises(LookupError, match="available: torch, torch_scatter"):
        get_backend("cuda_magic")


@needs_torch_scatter
@pytest.mark.parametrize("reduce", REDUCTIONS)
def test_backends_agree_on_values_and_gradients(reduce: str) -> None:
    src = torch.randn(5000, 16, dtype=torch.float64)
    index = torch.randint(0, 300, (5000,))
    outputs, grads = [], []
    for name in ("torch", "torch_scatter"):
        leaf = src.clone().requires_grad_(True)
        out = scatter(leaf, index, 320, reduce, backend=name)
        weights = torch.linspace(-1, 1, out.numel(), dtype=out.dtype).view_as(out)
        (grad,) = torch.autograd.grad((out * weights).sum(), leaf)
        outputs.append(out.detach())
        grads.append(grad)
    assert torch.allclose(outputs[0], outputs[1])
    assert torch.allclose(grads[0], grads[1])  # random floats: no ties for max

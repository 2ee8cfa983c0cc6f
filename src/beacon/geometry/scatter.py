"""Segment reductions ("scatter") with interchangeable backends.

``scatter(src (N, C), index (N,), dim_size, reduce) -> (dim_size, C)`` reduces the rows of ``src`` that share
an index. Empty segments are 0 for every reduction. All backends are differentiable; for ``max`` the gradient
goes to the maximal element (ties may split it differently between backends).

Backends, chosen by name (``backend="torch"``) or by config (``conf/model/scatter/<name>.yaml``):
- ``torch``: native ``index_add_`` / ``scatter_reduce_`` — no extension, works everywhere.
- ``torch_scatter``: the torch-scatter extension (``pip install --no-build-isolation torch-scatter``).
"""

from __future__ import annotations

from typing import Literal, Protocol, runtime_checkable

import torch

from beacon.registry import REGISTRY, define_kind, register

Reduce = Literal["sum", "mean", "max"]
REDUCTIONS: tuple[str, ...] = ("sum", "mean", "max")


@runtime_checkable
class ScatterBackend(Protocol):
    """Reduces rows of ``src`` sharing an index: (N, C), (N,) -> (dim_size, C); empty segments are 0."""

    name: str

    def scatter(self, src: torch.Tensor, index: torch.Tensor, dim_size: int, reduce: Reduce) -> torch.Tensor: ...


define_kind("scatter", ScatterBackend, "segment sum/mean/max used by BEV pooling and voxelisation")


def _check(src: torch.Tensor, index: torch.Tensor, reduce: str) -> None:
    if reduce not in REDUCTIONS:
        raise ValueError(f"reduce must be one of {REDUCTIONS}, got {reduce!r}")
    if src.dim() != 2 or index.dim() != 1 or src.shape[0] != index.shape[0]:
        raise ValueError(f"expected src (N, C) and index (N,), got {tuple(src.shape)} and {tuple(index.shape)}")


@register("scatter", "torch")
class TorchScatter:
    """Native PyTorch: ``index_add_`` for sum and mean, ``scatter_reduce_(amax)`` for max."""

    name = "torch"

    def scatter(self, src: torch.Tensor, index: torch.Tensor, dim_size: int, reduce: Reduce) -> torch.Tensor:
        _check(src, index, reduce)
        out = src.new_zeros(dim_size, src.shape[1])
        if reduce == "max":
            expanded = index[:, None].expand_as(src)
            return out.scatter_reduce(0, expanded, src, reduce="amax", include_self=False)
        out = out.index_add(0, index, src)
        if reduce == "mean":
            counts = torch.bincount(index, minlength=dim_size).clamp_(min=1).to(src.dtype)
            out = out / counts[:, None]
        return out


@register("scatter", "torch_scatter")
class TorchScatterExtension:
    """The torch-scatter extension; raises a clear error when it is not installed."""

    name = "torch_scatter"

    def __init__(self) -> None:
        try:
            import torch_scatter
        except ImportError as error:  # pragma: no cover - depends on the environment
            raise ImportError(
                "backend 'torch_scatter' needs the torch-scatter extension: "
                "pip install --no-build-isolation --no-cache-dir torch-scatter (or use backend 'torch')"
            ) from error
        self._module = torch_scatter

    def scatter(self, src: torch.Tensor, index: torch.Tensor, dim_size: int, reduce: Reduce) -> torch.Tensor:
        _check(src, index, reduce)
        return self._module.scatter(src, index, dim=0, dim_size=dim_size, reduce=reduce)


def torch_scatter_available() -> bool:
    """Whether the torch-scatter extension imports in this environment."""
    try:
        import torch_scatter  # noqa: F401
    except ImportError:
        return False
    return True


_INSTANCES: dict[str, ScatterBackend] = {}


def get_backend(backend: str | ScatterBackend) -> ScatterBackend:
    """A backend by registered name (cached instance), or the backend object itself."""
    if not isinstance(backend, str):
        return backend
    if backend not in _INSTANCES:
        _INSTANCES[backend] = REGISTRY.get("scatter", backend)()
    return _INSTANCES[backend]


def scatter(
    src: torch.Tensor, index: torch.Tensor, dim_size: int, reduce: Reduce = "sum", backend: str = "torch"
) -> torch.Tensor:
    """Reduce rows of src (N, C) by index (N,) into (dim_size, C) with the chosen backend."""
    return get_backend(backend).scatter(src, index, dim_size, reduce)

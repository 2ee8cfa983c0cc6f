"""Contract of the ``gate`` kind: (image or None, M, geometry or None) -> (B, out_channels, G, G).

A gate exposes ``image_channels`` and ``geometry_channels`` (0 = that branch is off and passed as None).
"""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.kinds import Gate
from tests.contracts.image_branch import check_gradients

KIND = "gate"


def check(component: Gate) -> None:
    assert isinstance(component, Gate) and isinstance(component, nn.Module)
    batch, size = 2, 16
    sources = {}
    for name in ("image", "geometry"):
        channels = getattr(component, f"{name}_channels")
        sources[name] = torch.randn(batch, channels, size, size, requires_grad=True) if channels else None
    freespace = torch.rand(batch, 1, size, size)
    component.train()
    out = component(sources["image"], freespace, sources["geometry"])
    assert out.shape == (batch, component.out_channels, size, size)
    assert out.is_floating_point() and torch.isfinite(out).all()
    check_gradients(component, out)
    for name, features in sources.items():
        if features is not None:
            assert features.grad is not None and features.grad.abs().sum() > 0, f"no gradient reached the {name}"

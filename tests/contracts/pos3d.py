"""Contract of ``pos3d``: (N, P, C) features in, same shape out; patches without depth are left unchanged."""

from __future__ import annotations

import torch

KIND = "pos3d"


def check(component) -> None:
    width = 128  # the tiny VLM's vision width that conf/model/pos3d/*.yaml interpolates
    features = torch.randn(3, 10, width, requires_grad=True)
    xyz = torch.randn(3, 10, 3) * 3
    valid = torch.rand(3, 10) > 0.3
    out = component(features, xyz, valid)
    assert out.shape == features.shape and out.dtype == features.dtype
    assert torch.equal(out[~valid], features[~valid]), "patches without valid depth must pass unchanged"
    out.sum().backward()
    assert features.grad is not None
    for parameter in component.parameters():
        assert parameter.grad is not None, "a trainable E3D parameter got no gradient"

"""Contract of the ``geometry_branch`` kind: depth to (B, out_channels, G, G) on the component's own grid."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from beacon.models.kinds import GeometryBranch
from beacon.models.off_branch import is_off
from tests.contracts.image_branch import check_gradients, synthetic_observation

KIND = "geometry_branch"


def check(component: GeometryBranch) -> None:
    _, depth, intrinsics, cam_to_agent = synthetic_observation()
    if is_off(component):
        assert component.out_channels == 0
        with pytest.raises(RuntimeError, match="off"):
            component(depth, intrinsics, cam_to_agent)
        return
    assert isinstance(component, GeometryBranch) and isinstance(component, nn.Module)
    component.train()
    out = component(depth, intrinsics, cam_to_agent)
    size = component.grid.size
    assert out.shape == (2, component.out_channels, size, size)
    assert out.is_floating_point() and torch.isfinite(out).all()
    check_gradients(component, out)

"""Contract of the ``image_branch`` kind: views lifted to (B, out_channels, G, G) on the component's own grid.

Also holds the synthetic observation and the gradient check the other BEV contracts share.
"""

from __future__ import annotations

import pytest
import torch
from torch import nn

from beacon.geometry import rig
from beacon.models.kinds import ImageBranch
from beacon.models.off_branch import is_off

KIND = "image_branch"
CAMERA_HEIGHT_M = 1.25


def synthetic_observation(
    batch: int = 2, views: int = 4, size: tuple[int, int] = (56, 56)
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """rgb uint8 (B, V, 3, H, W), depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4).

    The real rig (90° views at 1.25 m) over a floor plane (z-depth h / ray_y below the horizon, invalid 0 above it)
    with a 0.8 m high box face at z-depth 2 m in a band of columns, the band shifted per sample.
    """
    height, width = size
    intrinsics, cam_to_agent = rig(num_views=views, hfov_deg=90.0, height_m=CAMERA_HEIGHT_M, size=size)
    focal, cy = float(intrinsics[0, 1, 1]), float(intrinsics[0, 1, 2])
    ray_y = (torch.arange(height) + 0.5 - cy) / focal  # camera-frame y (down) of each row's ray at z = 1
    floor = torch.where(ray_y > 0, CAMERA_HEIGHT_M / ray_y.clamp_min(1e-6), torch.zeros_like(ray_y))
    box_point_height = CAMERA_HEIGHT_M - 2.0 * ray_y  # agent-frame height of the row's ray at z-depth 2 m
    on_box = (box_point_height >= 0.0) & (box_point_height <= 0.8)
    depth = floor[None, None, :, None].repeat(batch, views, 1, width)
    for b in range(batch):
        columns = slice(width // 4 + b * width // 8, width // 2 + b * width // 8)
        depth[b, :, on_box, columns] = 2.0
    rgb = torch.randint(0, 256, (batch, views, 3, height, width), dtype=torch.uint8)
    return rgb, depth, intrinsics.expand(batch, -1, -1, -1), cam_to_agent.expand(batch, -1, -1, -1)


def check_gradients(module: nn.Module, output: torch.Tensor) -> None:
    """Every trainable parameter gets a finite, non-zero gradient from ``output``; frozen ones get none."""
    (output * torch.randn_like(output)).sum().backward()
    trainable = [(name, p) for name, p in module.named_parameters() if p.requires_grad]
    assert trainable, f"{type(module).__name__} has no trainable parameters"
    for name, parameter in module.named_parameters():
        if not parameter.requires_grad:
            assert parameter.grad is None, f"frozen parameter {name} got a gradient"
            continue
        assert parameter.grad is not None, f"no gradient reached {name}"
        assert torch.isfinite(parameter.grad).all(), f"non-finite gradient in {name}"
        assert parameter.grad.abs().sum() > 0, f"zero gradient in {name}"


def check(component: ImageBranch) -> None:
    rgb, depth, intrinsics, cam_to_agent = synthetic_observation()
    images = rgb.float() / 255.0
    if is_off(component):
        assert component.out_channels == 0
        with pytest.raises(RuntimeError, match="off"):
            component(images, depth, intrinsics, cam_to_agent)
        return
    assert isinstance(component, ImageBranch) and isinstance(component, nn.Module)
    component.train()
    out = component(images, depth, intrinsics, cam_to_agent)
    size = component.grid.size
    assert out.shape == (2, component.out_channels, size, size)
    assert out.is_floating_point() and torch.isfinite(out).all()
    assert (out.abs().sum(dim=1) > 0).any(dim=(1, 2)).all(), "no features reached the grid of some sample"
    check_gradients(component, out)

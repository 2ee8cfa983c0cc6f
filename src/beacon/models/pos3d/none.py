"""No 3D position encoding (the ``no_3dpe`` ablation): patch tokens pass unchanged."""

from __future__ import annotations

import torch
from torch import nn

from beacon.registry import register


@register("pos3d", "none")
class NoPositionEncoding3D(nn.Module):
    """The identity: features (N, P, C) -> (N, P, C)."""

    def __init__(self, width: int = 0) -> None:
        super().__init__()

    def forward(self, features: torch.Tensor, patch_xyz: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return features

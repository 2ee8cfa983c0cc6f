"""The ego-centric 3D position encoding E3D: a two-layer MLP of each patch's agent-frame position."""

from __future__ import annotations

import torch
from torch import nn

from beacon.registry import register


@register("pos3d", "mlp")
class MLPPositionEncoding3D(nn.Module):
    """E3D([x, y, z] / scale, valid) -> vision width, added to the patch token (zero for patches without depth).

    Linear(4, hidden) → LayerNorm → ReLU → Linear(hidden, width); the last layer starts with small weights
    (gain ``init_gain``) so that adding E3D barely perturbs a pretrained vision tower at the start.
    """

    def __init__(self, width: int, hidden: int = 256, scale_m: float = 6.4, init_gain: float = 0.01) -> None:
        super().__init__()
        self.scale_m = scale_m
        self.mlp = nn.Sequential(nn.Linear(4, hidden), nn.LayerNorm(hidden), nn.ReLU(), nn.Linear(hidden, width))
        nn.init.xavier_uniform_(self.mlp[0].weight)
        nn.init.xavier_uniform_(self.mlp[3].weight, gain=init_gain)
        nn.init.zeros_(self.mlp[3].bias)

    def forward(self, features: torch.Tensor, patch_xyz: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """features (N, P, C), patch_xyz (N, P, 3), valid (N, P) -> (N, P, C)."""
        code = torch.cat([patch_xyz / self.scale_m, valid[..., None].to(patch_xyz.dtype)], dim=-1)
        encoding = self.mlp(code.to(features.dtype)) * valid[..., None].to(features.dtype)
        return features + encoding

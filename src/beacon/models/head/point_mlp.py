"""``head=point_mlp``: regress the target point from F_NAV (the "VLM + point head" baseline)."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.kinds import HeadOutput
from beacon.registry import register


@register("head", "point_mlp")
class PointMLPHead(nn.Module):
    """MLP(F_NAV) -> (x, y) in agent-frame metres; unbounded, so a prediction may leave the grid (counted by SIR)."""

    output = "point"
    uses_bev = False

    def __init__(self, nav_dim: int, hidden: int = 256) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(nav_dim, hidden), nn.GELU(), nn.Linear(hidden, 2))

    def forward(
        self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor, bev: torch.Tensor | None
    ) -> HeadOutput:
        return HeadOutput("point", xy=self.mlp(nav))

    def predict_xy(self, output: HeadOutput) -> torch.Tensor:
        return output.xy

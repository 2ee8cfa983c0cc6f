"""``head=mlp_heatmap``: a heatmap from F_NAV alone (the "no BEV encoder" ablation)."""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.head.grid_argmax import argmax_xy
from beacon.models.kinds import HeadOutput
from beacon.registry import register


@register("head", "mlp_heatmap")
class MLPHeatmapHead(nn.Module):
    """MLP(F_NAV) -> G×G logits. nav (B, D) -> logits (B, G, G)."""

    output = "heatmap"
    uses_bev = False

    def __init__(self, nav_dim: int, grid_extent_m: float, grid_cell_m: float, hidden: int = 512) -> None:
        super().__init__()
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.mlp = nn.Sequential(nn.Linear(nav_dim, hidden), nn.GELU(), nn.Linear(hidden, self.grid.size**2))

    def forward(
        self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor, bev: torch.Tensor | None
    ) -> HeadOutput:
        return HeadOutput("heatmap", logits=self.mlp(nav).view(-1, self.grid.size, self.grid.size))

    def predict_xy(self, output: HeadOutput) -> torch.Tensor:
        return argmax_xy(output.logits, self.grid)

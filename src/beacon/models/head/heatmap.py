"""``head=heatmap``: the post-fusion decoder's map (the full BEACON model)."""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.head.grid_argmax import argmax_xy
from beacon.models.kinds import FusionOutput, HeadOutput
from beacon.registry import register


@register("head", "heatmap")
class HeatmapHead(nn.Module):
    """Runs the fusion decoder on (F_BEV, F_NAV); predict_xy is the argmax cell centre."""

    output = "heatmap"
    uses_bev = True

    def __init__(self, fusion: nn.Module, grid_extent_m: float, grid_cell_m: float) -> None:
        super().__init__()
        self.fusion = fusion
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)

    def forward(
        self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor, bev: torch.Tensor | None
    ) -> HeadOutput:
        if bev is None:
            raise ValueError(
                "head=heatmap needs a BEV encoder; without one use head=mlp_heatmap (+ablation=no_bev_encoder)"
            )
        fused = self.fusion(bev, nav, hidden, hidden_mask)
        if isinstance(fused, FusionOutput):
            return HeadOutput(
                "heatmap",
                logits=fused.logits,
                referent=fused.referent,
                guess=fused.guess,
                named=fused.named,
                offset=fused.offset,
                key_named=fused.key_named,
            )
        return HeadOutput("heatmap", logits=fused)

    def predict_xy(self, output: HeadOutput) -> torch.Tensor:
        return argmax_xy(output.logits, self.grid)

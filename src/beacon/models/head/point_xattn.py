"""``head=point_xattn``: F_NAV attends to the F_BEV cells, then an MLP regresses the point ("no BEV output")."""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.kinds import HeadOutput
from beacon.registry import register


@register("head", "point_xattn")
class PointCrossAttentionHead(nn.Module):
    """Query Linear(F_NAV); keys/values: 1×1-projected F_BEV cells plus a learned encoding of their (x, y) centres;
    multi-head cross-attention; MLP([query, attended]) -> (x, y) metres. nav (B, D), bev (B, C, G, G) -> (B, 2)."""

    output = "point"
    uses_bev = True

    def __init__(
        self,
        nav_dim: int,
        bev_channels: int,
        grid_extent_m: float,
        grid_cell_m: float,
        width: int = 128,
        heads: int = 4,
        hidden: int = 256,
    ) -> None:
        super().__init__()
        grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.register_buffer("cells", grid.cell_centers().reshape(-1, 2) / grid.extent_m, persistent=False)
        self.query = nn.Linear(nav_dim, width)
        self.keys = nn.Conv2d(bev_channels, width, 1)
        self.position = nn.Linear(2, width)
        self.attention = nn.MultiheadAttention(width, heads, batch_first=True)
        self.mlp = nn.Sequential(nn.Linear(2 * width, hidden), nn.GELU(), nn.Linear(hidden, 2))

    def forward(
        self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor, bev: torch.Tensor | None
    ) -> HeadOutput:
        if bev is None:
            raise ValueError("head=point_xattn needs a BEV encoder; without one use head=point_mlp (+ablation=no_bev)")
        cells = self.keys(bev).flatten(2).transpose(1, 2) + self.position(self.cells)  # (B, G², width)
        query = self.query(nav)[:, None]
        attended, _ = self.attention(query, cells, cells, need_weights=False)
        return HeadOutput("point", xy=self.mlp(torch.cat([query, attended], dim=-1))[:, 0])

    def predict_xy(self, output: HeadOutput) -> torch.Tensor:
        return output.xy

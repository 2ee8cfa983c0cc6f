"""``fusion=xattn``: instruction-conditioned fusion — every BEV cell attends to the instruction's token states.

Beyond the paper (its decoder, ``fusion=convfuser``, only sees F_NAV through a broadcast map); what it was
measured to do is in experiments/grounding/README.md. The layers:

1. F_BEV pooled to a coarser ``work_size`` grid, projected to ``channels``, plus five coordinate channels
   (x, y, r, cos θ, sin θ of the cell centre, agent frame);
2. each cell attends (multi-head, padding masked, residual + LayerNorm) to the LayerNormed final hidden states of
   the instruction tokens and [NAV];
3. a ``similarity_heads``-head dot-product map between the [NAV] state and the cell features, as extra channels;
4. the NAV→BEV map at the working size, concatenated;
5. 3×3 convolutions with dilations ``dilations``; a 1×1 output, upsampled bilinearly to G.
"""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.fusion.cell_coordinates import coordinate_channels
from beacon.models.fusion.nav_to_bev import NavToBEV
from beacon.registry import register


@register("fusion", "xattn")
class CrossAttentionFusion(nn.Module):
    """bev (B, C, G, G), nav (B, D), hidden (B, T, D), hidden_mask (B, T) bool (instruction tokens and [NAV])
    -> logits (B, G, G). See the module docstring for the layers."""

    def __init__(
        self,
        bev_channels: int,
        nav_dim: int,
        grid_size: int,
        grid_extent_m: float,
        grid_cell_m: float,
        work_size: int = 32,
        channels: int = 64,
        heads: int = 4,
        similarity_heads: int = 8,
        nav_channels: int = 16,
        nav_start_size: int = 8,
        dilations: tuple[int, ...] = (1, 2, 4, 1),
    ) -> None:
        super().__init__()
        if grid_size % work_size:
            raise ValueError(f"work_size {work_size} must divide the grid size {grid_size}")
        if channels % similarity_heads or channels % heads:
            raise ValueError(f"channels {channels} must be divisible by heads {heads} and {similarity_heads}")
        grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.grid_size, self.work_size, self.similarity_heads = grid_size, work_size, similarity_heads
        self.register_buffer("coords", coordinate_channels(grid, work_size), persistent=False)
        self.cells = nn.Sequential(nn.Conv2d(bev_channels + 5, channels, 1), nn.GELU())
        self.text_norm = nn.LayerNorm(nav_dim)
        self.attention = nn.MultiheadAttention(channels, heads, kdim=nav_dim, vdim=nav_dim, batch_first=True)
        self.cell_norm = nn.LayerNorm(channels)
        self.nav_query = nn.Linear(nav_dim, channels)
        self.nav_to_bev = NavToBEV(nav_dim, work_size, nav_channels, nav_start_size)
        layers: list[nn.Module] = []
        width = channels + similarity_heads + nav_channels
        for dilation in dilations:
            layers += [
                nn.Conv2d(width, channels, 3, padding=dilation, dilation=dilation, bias=False),
                nn.BatchNorm2d(channels),
                nn.ReLU(),
            ]
            width = channels
        self.decoder = nn.Sequential(*layers, nn.Conv2d(channels, 1, 1))

    def forward(
        self, bev: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> torch.Tensor:
        batch = bev.shape[0]
        pooled = nn.functional.adaptive_avg_pool2d(bev, self.work_size)
        coords = self.coords.to(pooled.dtype).expand(batch, -1, -1, -1)
        cells = self.cells(torch.cat([pooled, coords], dim=1))  # (B, c, S, S)
        queries = cells.flatten(2).transpose(1, 2)  # (B, S², c)
        text = self.text_norm(hidden)
        attended, _ = self.attention(queries, text, text, key_padding_mask=~hidden_mask.bool(), need_weights=False)
        queries = self.cell_norm(queries + attended)
        heads = self.similarity_heads
        per_head = queries.shape[-1] // heads
        nav_heads = self.nav_query(nav).view(batch, 1, heads, per_head)
        similarity = (queries.view(batch, -1, heads, per_head) * nav_heads).sum(-1) / per_head**0.5  # (B, S², h)
        size = self.work_size
        features = torch.cat(
            [
                queries.transpose(1, 2).reshape(batch, -1, size, size),
                similarity.transpose(1, 2).reshape(batch, heads, size, size),
                self.nav_to_bev(nav),
            ],
            dim=1,
        )
        logits = self.decoder(features)
        if size != self.grid_size:
            logits = nn.functional.interpolate(logits, size=self.grid_size, mode="bilinear", align_corners=False)
        return logits[:, 0]

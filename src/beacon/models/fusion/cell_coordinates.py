"""Coordinate channels of the BEV cells, for fusions that let each cell know where it is."""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid


def coordinate_channels(grid: BEVGrid, size: int) -> torch.Tensor:
    """(5, size, size): x / extent, y / extent, r / extent, cos θ, sin θ of the cell centres of ``grid`` pooled to
    ``size`` cells a side (the agent at the centre, x forward, y left)."""
    centres = grid.cell_centers().permute(2, 0, 1)[None]  # (1, 2, G, G)
    centres = nn.functional.adaptive_avg_pool2d(centres, size)[0] / grid.extent_m
    x, y = centres[0], centres[1]
    r = torch.sqrt(x**2 + y**2)
    theta = torch.atan2(y, x)
    return torch.stack([x, y, r, torch.cos(theta), torch.sin(theta)])

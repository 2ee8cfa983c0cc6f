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


def cell_centres(grid: BEVGrid, size: int) -> torch.Tensor:
    """(size², 2): the agent-frame centres in metres of ``grid``'s cells pooled to ``size`` a side, row-major (the
    cells a :class:`~beacon.models.kinds.Referent` distribution is over)."""
    return (coordinate_channels(grid, size)[:2] * grid.extent_m).flatten(1).T.contiguous()


def referent_frame(origin: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """origin (..., 2) agent-frame metres -> the unit vectors (..., 2) along the agent→origin direction and across
    it (along rotated 90° counter-clockwise): the frame in which a relation to a referent is a fixed offset."""
    along = origin / torch.linalg.vector_norm(origin, dim=-1, keepdim=True).clamp_min(1e-3)
    return along, torch.stack([-along[..., 1], along[..., 0]], dim=-1)

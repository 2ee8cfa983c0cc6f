"""The navigation target of a heatmap: the centre of its argmax cell."""

from __future__ import annotations

import torch

from beacon.geometry import BEVGrid


def argmax_xy(logits: torch.Tensor, grid: BEVGrid) -> torch.Tensor:
    """logits (B, G, G) -> (B, 2) agent-frame metres of the highest-scoring cell's centre."""
    flat = logits.flatten(1).argmax(dim=1)
    ij = torch.stack([flat // grid.size, flat % grid.size], dim=1)
    return grid.cell_to_xy(ij).to(logits.dtype)

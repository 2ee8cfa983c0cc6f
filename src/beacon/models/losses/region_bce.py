"""``loss=region_bce``: BCE of every BEV cell against the geodesic target region (paper §IV-D)."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.kinds import HeadOutput
from beacon.registry import register


@register("loss", "region_bce")
class RegionBCELoss(nn.Module):
    """Mean over cells of BCE(logits, region_mask); cells outside the region are the explicit negatives.
    ``pos_weight`` > 1 up-weights the (few) region cells."""

    requires = "heatmap"

    def __init__(self, pos_weight: float = 1.0) -> None:
        super().__init__()
        self.pos_weight = pos_weight

    def forward(self, output: HeadOutput, batch: dict) -> torch.Tensor:
        if output.kind != "heatmap":
            raise ValueError(f"loss=region_bce needs a heatmap head, got a {output.kind} head; use loss=point")
        target = batch["region_mask"].to(output.logits.dtype)
        weight = torch.tensor(self.pos_weight, dtype=output.logits.dtype, device=output.logits.device)
        return nn.functional.binary_cross_entropy_with_logits(output.logits, target, pos_weight=weight)

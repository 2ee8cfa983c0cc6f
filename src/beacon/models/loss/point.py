"""``loss=point``: smooth-L1 between the regressed point and the target (point heads)."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.kinds import HeadOutput
from beacon.models.loss.terms import TermsLoss
from beacon.registry import register


@register("loss", "point")
class PointLoss(TermsLoss):
    """Smooth-L1 (``beta`` metres) on agent-frame xy, summed over x and y, mean over the batch."""

    requires = "point"

    def __init__(self, beta: float = 0.5) -> None:
        super().__init__()
        self.beta = beta

    def terms(self, output: HeadOutput, batch: dict) -> dict[str, torch.Tensor]:
        """{"point": the smooth-L1}."""
        if output.kind != "point":
            raise ValueError(f"loss=point needs a point head, got a {output.kind} head; use loss=region_bce")
        xy = output.xy.float()  # the loss in float32 under autocast too: a bf16 target would be rounded
        error = nn.functional.smooth_l1_loss(xy, batch["target_xy"].to(xy.dtype), beta=self.beta, reduction="none")
        return {"point": error.sum(-1).mean()}

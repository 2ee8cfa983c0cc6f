"""``loss=lm``: Stage 1's language-modelling loss on the templated answer tokens only."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.kinds import VLMOutput
from beacon.registry import register


@register("loss", "lm")
class LanguageModellingLoss(nn.Module):
    """Next-token cross-entropy: logits at position t predict labels at t + 1; labels are −100 off the answer."""

    requires = "lm"

    def forward(self, output: VLMOutput, batch: dict) -> torch.Tensor:
        if output.logits is None or output.labels is None:
            raise ValueError("loss=lm needs the VLM run with answers (Stage 1)")
        logits, labels = output.logits[:, :-1], output.labels[:, 1:]
        return nn.functional.cross_entropy(
            logits.reshape(-1, logits.shape[-1]).float(), labels.reshape(-1), ignore_index=-100
        )

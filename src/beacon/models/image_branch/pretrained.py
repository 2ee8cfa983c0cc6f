"""What the image branches around a pretrained network share: freezing it as the paper freezes DINOv2."""

from __future__ import annotations

import torch
from torch import nn


class PretrainedImageBranch(nn.Module):
    """An image branch whose attribute ``PRETRAINED`` names a pretrained network. With ``self.freeze`` (set
    :meth:`freeze_pretrained` in the constructor) that network gets no gradient, runs without autograd
    (:meth:`run_pretrained`) and stays in eval mode whatever ``train()`` says; the rest of the branch trains."""

    PRETRAINED = "backbone"
    freeze: bool

    def pretrained(self) -> nn.Module:
        return getattr(self, self.PRETRAINED)

    def freeze_pretrained(self, freeze: bool) -> None:
        self.freeze = freeze
        if freeze:
            self.pretrained().requires_grad_(False)
            self.pretrained().eval()

    def train(self, mode: bool = True) -> PretrainedImageBranch:
        super().train(mode)
        if self.freeze:
            self.pretrained().eval()
        return self

    def run_pretrained(self, forward, images: torch.Tensor) -> torch.Tensor:
        """``forward(images)`` (a method of the pretrained network), without autograd when it is frozen."""
        with torch.set_grad_enabled(torch.is_grad_enabled() and not self.freeze):
            return forward(images)

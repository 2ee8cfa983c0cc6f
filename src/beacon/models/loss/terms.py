"""The base of the Stage-2 objectives: a loss made of named, weighted terms whose sum is the loss, so that
training can log each term beside the total (``stage2/loss_<term>``)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import nn

from beacon.models.kinds import HeadOutput


class TermsLoss(nn.Module, ABC):
    """Subclasses define :meth:`terms`; calling the module returns their sum (a scalar)."""

    @abstractmethod
    def terms(self, output: HeadOutput, batch: dict) -> dict[str, torch.Tensor]:
        """The loss's weighted terms by name, each a scalar; their sum is the loss."""

    def forward(self, output: HeadOutput, batch: dict) -> torch.Tensor:
        return sum(self.terms(output, batch).values())

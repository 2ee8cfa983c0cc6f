"""The mean of the instruction's final hidden states, for fusions that read the whole instruction, not [NAV] alone."""

from __future__ import annotations

import torch


def token_mean(hidden: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """hidden (B, T, D), mask (B, T) bool (the instruction tokens and [NAV]) -> the mean over each sample's masked
    positions (B, D); a sample with none gives zeros."""
    kept = mask.unsqueeze(-1)
    total = torch.where(kept, hidden, torch.zeros((), dtype=hidden.dtype, device=hidden.device)).sum(1)
    return total / kept.sum(1).clamp_min(1).to(hidden.dtype)

"""Samples of a batch that share an observation (several instructions about the same views): the parts of the model
that read only the views — the BEV encoder, the VLM's image tokens, and the language model on the prompt's common
prefix (the views come first and the attention is causal) — run once per observation.

``batch["observation"]`` (B,) int64 is equal for the samples of one observation (``beacon.data.datamodule.collate``
numbers them; a label, not a position, so a sub-batch keeps it valid). Running a module on the first samples alone and
indexing its output back to (B, …) gives every sample the output it would get alone; gradients of the shared rows
add up over their instructions, exactly as the per-sample forward's would. In training, batch norm then takes its
statistics over the distinct observations rather than over their repeats, and dropout inside the shared prefix
draws one mask per observation.
"""

from __future__ import annotations

import torch

#: The batch keys that describe an observation's views (docs/geometry.md).
VIEW_KEYS = ("rgb", "depth", "intrinsics", "cam_to_agent")


def distinct_observations(batch: dict) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(first (U,), inverse (B,)): the batch positions of the U distinct observations, and each sample's row among
    them — or None when the batch does not say, or every sample has its own observation."""
    observation = batch.get("observation")
    if observation is None:
        return None
    labels, inverse = torch.unique(observation, sorted=True, return_inverse=True)
    if labels.numel() == observation.numel():
        return None
    positions = torch.arange(observation.numel(), device=observation.device)
    first = torch.full_like(labels, observation.numel()).scatter_reduce_(0, inverse, positions, "amin")
    return first, inverse


def views_of(batch: dict, first: torch.Tensor | None) -> dict[str, torch.Tensor]:
    """The view tensors of the samples ``first`` (all of them for None)."""
    if first is None:
        return {key: batch[key] for key in VIEW_KEYS}
    return {key: batch[key][first.to(batch[key].device)] for key in VIEW_KEYS}

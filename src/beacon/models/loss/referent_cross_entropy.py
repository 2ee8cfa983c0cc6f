"""Referent supervision: cross-entropy of a fusion's :class:`~beacon.models.kinds.Referent` distributions against
where the instruction's referred objects are (``referred_xy``, generator ``procedural-5`` and later).

Beyond the paper. The landmark family's target is an offset from a named object; learning *which* object from the
target region alone is slow on the embedded benchmark (experiments/grounding/). The data knows the referred
objects' footprint centres, so a fusion that locates referents (``fusion=referent``) can be told directly: referent
slot r of a sample is pulled towards a Gaussian of width ``sigma_m`` around its r-th referred object. Samples
without referred objects (ego, layout) and objects outside the grid add nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from beacon.models.kinds import Referent


def referred_targets(
    referred_xy: Sequence[Sequence[Sequence[float]] | None], slots: int, extent_m: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample lists of referred centres -> targets (B, slots, 2) metres and mask (B, slots) bool: slot r holds
    the sample's r-th referred object when it has one inside the grid (|x|, |y| < ``extent_m``)."""
    if any(points is None for points in referred_xy):
        raise ValueError(
            "the referent loss needs every sample's referred_xy, which datasets from generators older than "
            "procedural-5 lack: rebuild the dataset (python -m beacon.data.build data.overwrite=true)"
        )
    targets = torch.zeros(len(referred_xy), slots, 2, dtype=torch.float64)
    mask = torch.zeros(len(referred_xy), slots, dtype=torch.bool)
    for b, points in enumerate(referred_xy):
        for r, point in enumerate(list(points)[:slots]):
            targets[b, r] = torch.as_tensor(point, dtype=torch.float64)
            mask[b, r] = bool((targets[b, r].abs() < extent_m).all())
    return targets, mask


def referent_loss(
    referent: Referent, referred_xy: Sequence[Sequence[Sequence[float]] | None], sigma_m: float, extent_m: float
) -> torch.Tensor:
    """Mean over supervised (sample, slot) pairs of −Σ_cells q log p, q ∝ exp(−d² / 2σ²) with d the distance from
    the cell centre to the referred object's centre; 0 (with a gradient path) when the batch has no pair."""
    log_p, cells = referent.log_p, referent.cells
    targets, mask = referred_targets(referred_xy, log_p.shape[1], extent_m)
    targets, mask = targets.to(log_p), mask.to(log_p.device)
    squared = ((cells.to(log_p)[None, None] - targets[:, :, None]) ** 2).sum(-1)  # (B, R, S²)
    q = torch.softmax(-squared / (2 * sigma_m**2), dim=-1)
    cross_entropy = -(q * log_p).sum(-1)  # (B, R)
    if not mask.any():
        return log_p.sum() * 0.0
    return cross_entropy[mask].mean()

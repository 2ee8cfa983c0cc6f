"""Whether a fusion that locates referents (``fusion=referent``) finds the object an instruction names."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from beacon.models.kinds import Referent


def located_xy(referent: Referent) -> torch.Tensor:
    """(B, R, 2) the centre of each referent slot's most likely cell, agent-frame metres."""
    return referent.cells[referent.log_p.argmax(dim=-1)]


def located_hits(
    located: torch.Tensor, referred_xy: Sequence[Sequence[Sequence[float]] | None], radius_m: float
) -> tuple[list[int], torch.Tensor]:
    """The samples with a referred object (their indices) and, for each, whether its slot-0 location ``located``
    (N, 2) lies within ``radius_m`` of the first one (bool, len(rows))."""
    rows = [k for k, points in enumerate(referred_xy) if points]
    if not rows:
        return rows, torch.zeros(0, dtype=torch.bool)
    first = torch.tensor([referred_xy[k][0] for k in rows], dtype=located.dtype)
    return rows, torch.linalg.vector_norm(located[rows] - first, dim=-1) <= radius_m


def located_share(
    located: torch.Tensor, referred_xy: Sequence[Sequence[Sequence[float]] | None], radius_m: float
) -> float:
    """Percentage of samples with a referred object whose slot-0 location ``located`` (N, 2) lies within
    ``radius_m`` of it (NaN when none has one)."""
    rows, hits = located_hits(located, referred_xy, radius_m)
    return 100.0 * float(hits.float().mean()) if rows else float("nan")

"""Offset supervision: the target's offset from the first referred object, in that object's frame.

Beyond the paper. A landmark target is fixed about the object the instruction names ("behind the red sofa": beyond
it, seen from the agent), so in the frame of the agent→object direction the offset depends on the words alone. A
fusion with ``offset_guess`` (``fusion=referent``) reads that offset off [NAV] and draws it at the object it
located; this loss pulls the read offset toward the true one, measured from the first referred object's footprint
centre (``referred_xy``) to the target (``target_xy``). Samples without a referred object inside the grid (ego,
most layout) add nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from beacon.models.fusion.cell_coordinates import referent_frame
from beacon.models.loss.referent_cross_entropy import referred_targets


def frame_offset(point: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
    """point, origin (..., 2) agent-frame metres -> point − origin (..., 2) metres along and across the agent→origin
    direction (:func:`~beacon.models.fusion.cell_coordinates.referent_frame`)."""
    along_dir, across_dir = referent_frame(origin)
    offset = point - origin
    return torch.stack([(offset * along_dir).sum(-1), (offset * across_dir).sum(-1)], dim=-1)


def offset_loss(
    offset: torch.Tensor,
    referred_xy: Sequence[Sequence[Sequence[float]] | None],
    target_xy: torch.Tensor,
    extent_m: float,
) -> torch.Tensor:
    """offset (B, 2) read offsets -> the mean smooth-L1 (β 1 m) against :func:`frame_offset` of the target from the
    first referred object, over the samples that have one inside the grid; 0 (with a gradient path) without one."""
    origins, mask = referred_targets(referred_xy, 1, extent_m)
    mask = mask[:, 0].to(offset.device)
    if not mask.any():
        return offset.sum() * 0.0
    truth = frame_offset(target_xy.to(origins), origins[:, 0]).to(offset)
    return nn.functional.smooth_l1_loss(offset[mask], truth[mask], beta=1.0)

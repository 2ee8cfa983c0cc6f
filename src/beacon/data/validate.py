"""Checking an observation batch before it reaches a model: a clear message for what cannot be used, a counted
repair for what can.

Refused with :class:`InputError` (the message names the argument, what was expected and what came): wrong
dtypes, shapes that disagree with each other or with the layout of docs/geometry.md, a number of views other than the
model's, non-finite or non-positive focal lengths, non-rigid ``cam_to_agent`` (rotation not orthonormal within
``1e-3``, a reflection, or a bottom row other than ``0 0 0 1``), and empty instructions.

Repaired and counted: depth values that are NaN, infinite or negative become 0 — the "invalid" value every
geometry op already skips — and the count is returned (and warned about once per call). The construction
pipeline applies the same :func:`sanitise_depth` to every rendered view and records the count per observation.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import torch


class InputError(ValueError):
    """An input that cannot be used as given."""


RIGID_TOLERANCE = 1e-3


def _expect(condition: bool, message: str) -> None:
    if not condition:
        raise InputError(message)


def check_rigid(cam_to_agent: torch.Tensor, name: str = "cam_to_agent") -> None:
    """Refuse any (..., 4, 4) transform that is not a rotation plus a translation."""
    _expect(bool(torch.isfinite(cam_to_agent).all()), f"{name} contains NaN or infinite values")
    rotation = cam_to_agent[..., :3, :3].double()
    identity = torch.eye(3, dtype=torch.float64)
    error = (rotation.transpose(-1, -2) @ rotation - identity).abs().amax(dim=(-1, -2))
    bottom = cam_to_agent[..., 3, :].double() - torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.float64)
    worst = int(error.flatten().argmax())
    _expect(
        bool((error <= RIGID_TOLERANCE).all()),
        f"{name} is not rigid: its rotation part deviates from orthonormal by {float(error.flatten()[worst]):.3g} "
        f"(tolerance {RIGID_TOLERANCE}) at flat view index {worst}; pass rotation + translation only (no scale/shear)",
    )
    _expect(bool((torch.linalg.det(rotation) > 0).all()), f"{name} contains a reflection (rotation determinant < 0)")
    _expect(bool((bottom.abs() <= RIGID_TOLERANCE).all()), f"{name}'s bottom row must be [0, 0, 0, 1]")


def sanitise_depth(depth):
    """Depth (any shape, numpy or torch) with NaN, infinite and negative values set to 0, and how many there were.
    Returns the input itself when it is clean."""
    if isinstance(depth, torch.Tensor):
        invalid = ~torch.isfinite(depth) | (depth < 0)
        count = int(invalid.sum())
        return (depth.masked_fill(invalid, 0.0) if count else depth), count
    invalid = ~np.isfinite(depth) | (depth < 0)
    count = int(invalid.sum())
    return (np.where(invalid, 0.0, depth).astype(depth.dtype) if count else depth), count


def check_batch(batch: dict[str, Any], num_views: int | None = None) -> dict[str, Any]:
    """Validate the observation keys of a batch (docs/geometry.md); returns a copy whose ``depth`` has invalid
    values zeroed, with ``invalid_depth`` (int) added. ``num_views``: the model's view count, when it is fixed."""
    for key in ("rgb", "depth", "intrinsics", "cam_to_agent", "instruction"):
        _expect(key in batch, f"the batch has no {key!r} (keys: {sorted(batch)})")
    rgb, depth, intrinsics, cam_to_agent = (batch[k] for k in ("rgb", "depth", "intrinsics", "cam_to_agent"))
    for key, value in (("rgb", rgb), ("depth", depth), ("intrinsics", intrinsics), ("cam_to_agent", cam_to_agent)):
        _expect(isinstance(value, torch.Tensor), f"{key} must be a torch.Tensor, got {type(value).__name__}")
    _expect(rgb.dtype == torch.uint8, f"rgb must be uint8 (0–255), got {rgb.dtype}")
    _expect(rgb.ndim == 5 and rgb.shape[2] == 3, f"rgb must be (B, V, 3, H, W), got {tuple(rgb.shape)}")
    b, v, _, h, w = rgb.shape
    _expect(depth.is_floating_point(), f"depth must be floating point metres, got {depth.dtype}")
    _expect(
        tuple(depth.shape) == (b, v, h, w), f"depth must be (B, V, H, W) = {(b, v, h, w)}, got {tuple(depth.shape)}"
    )
    _expect(
        tuple(intrinsics.shape) == (b, v, 3, 3), f"intrinsics must be {(b, v, 3, 3)}, got {tuple(intrinsics.shape)}"
    )
    _expect(
        tuple(cam_to_agent.shape) == (b, v, 4, 4),
        f"cam_to_agent must be {(b, v, 4, 4)}, got {tuple(cam_to_agent.shape)}",
    )
    if num_views is not None:
        _expect(v == num_views, f"the model takes {num_views} views, got {v}")
    focal = intrinsics[..., [0, 1], [0, 1]]
    _expect(
        bool(torch.isfinite(intrinsics).all() and (focal > 0).all()),
        "intrinsics must be finite with positive focal lengths fx, fy",
    )
    check_rigid(cam_to_agent)
    instructions = batch["instruction"]
    _expect(
        isinstance(instructions, (list, tuple)) and len(instructions) == b,
        f"instruction must be a list of {b} strings, got {type(instructions).__name__} of length "
        f"{len(instructions) if hasattr(instructions, '__len__') else '?'}",
    )
    empty = [k for k, text in enumerate(instructions) if not isinstance(text, str) or not text.strip()]
    _expect(not empty, f"instructions {empty} are empty or not strings")
    out = dict(batch)
    out["depth"], count = sanitise_depth(depth)
    out["invalid_depth"] = count
    if count:
        warnings.warn(
            f"{count} depth values were NaN, infinite or negative and are treated as invalid (0)", stacklevel=2
        )
    return out

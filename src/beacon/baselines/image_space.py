"""The zero-shot protocol for image-space pointing models (the paper's Table I rows for RoboPoint, RoboRefer and
GPT-4o), so any external model is scored the same way.

An :class:`ImagePointPredictor` sees views and an instruction and answers candidate points (view, u, v), u and v
normalised to [0, 1] (u along the image width, v down its height). Two modes:

- ``all_views``: the predictor sees the four views jointly;
- ``oracle_view``: it sees only the view whose optical axis is closest in yaw to the target's bearing (the view
  that "contains the target direction"; :func:`oracle_view`).

Each candidate becomes the agent-frame floor point under its pixel: the pixel ``(floor(v·H), floor(u·W))`` is
unprojected with that view's depth and its height dropped. The first candidate is the prediction; "best point"
is the diagnostic that picks, per sample, the candidate that scores best (most GeoAcc thresholds met, then
EucAcc, then not structurally invalid). A sample without a usable candidate (no answer, an unparsable one, a
point on invalid depth) is a miss: it is placed outside the grid, so it fails every accuracy and counts in SIR,
and it is reported in ``missing``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from beacon.geometry import BEVGrid, unproject_depth
from beacon.metrics.navigation import THRESHOLDS, per_sample

MODES = ("all_views", "oracle_view")
MISS_XY = (1.0e6, 1.0e6)  # far outside any grid


@dataclass(frozen=True)
class ImagePoint:
    view: int
    u: float
    v: float


@runtime_checkable
class ImagePointPredictor(Protocol):
    """``views``: (view index, rgb (H, W, 3) uint8) pairs it may look at -> candidate points, best first."""

    def __call__(self, views: Sequence[tuple[int, np.ndarray]], instruction: str) -> list[ImagePoint]: ...


def oracle_view(target_xy: np.ndarray, cam_to_agent: np.ndarray) -> int:
    """The view (of V) whose optical axis (camera +z in the agent frame) points closest in yaw to the target."""
    axes = np.asarray(cam_to_agent)[:, :2, 2]
    bearing = np.asarray(target_xy, dtype=np.float64) / max(float(np.linalg.norm(target_xy)), 1e-9)
    cosine = axes @ bearing / np.maximum(np.linalg.norm(axes, axis=1), 1e-9)
    return int(np.argmax(cosine))


def visible_views(sample: dict, mode: str) -> list[int]:
    """The view indices a predictor may see for ``sample`` under ``mode``."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if mode == "oracle_view":
        return [oracle_view(sample["target_xy"], sample["cam_to_agent"])]
    return list(range(len(sample["rgb"])))


def run_predictor(predictor: ImagePointPredictor, samples: Sequence[dict], mode: str) -> list[list[ImagePoint]]:
    """Ask ``predictor`` about every sample, showing it only the views ``mode`` allows; candidates naming a view
    it was not shown are discarded."""
    candidates = []
    for sample in samples:
        views = visible_views(sample, mode)
        points = predictor([(k, sample["rgb"][k]) for k in views], sample["instruction"])
        candidates.append([p for p in points if p.view in views])
    return candidates


def floor_point(point: ImagePoint, depth: np.ndarray, intrinsics: np.ndarray, cam_to_agent: np.ndarray):
    """Agent-frame (x, y) under the pixel of ``point``, or None when the view index is wrong or its depth invalid."""
    views, height, width = depth.shape
    if not 0 <= point.view < views or not (0.0 <= point.u <= 1.0 and 0.0 <= point.v <= 1.0):
        return None
    row, col = min(int(point.v * height), height - 1), min(int(point.u * width), width - 1)
    if not np.isfinite(depth[point.view, row, col]) or depth[point.view, row, col] <= 0:
        return None
    xyz = unproject_depth(
        torch.as_tensor(depth[point.view : point.view + 1], dtype=torch.float64),
        torch.as_tensor(intrinsics[point.view : point.view + 1], dtype=torch.float64),
        torch.as_tensor(cam_to_agent[point.view : point.view + 1], dtype=torch.float64),
    )[0, row, col]
    return np.array([float(xyz[0]), float(xyz[1])])


def _quality(hits: dict[str, np.ndarray], k: int) -> tuple:
    geo = sum(bool(hits[f"geo_acc@{t}"][k]) for t in THRESHOLDS)
    euc = sum(bool(hits[f"euc_acc@{t}"][k]) for t in THRESHOLDS)
    return geo, euc, not bool(hits["sir"][k])


def points_to_xy(
    candidates: Sequence[Sequence[ImagePoint]], samples: Sequence[dict], grid: BEVGrid
) -> tuple[np.ndarray, np.ndarray, int]:
    """Per sample, the floor points of its candidates -> (first-candidate xy (N, 2), best-candidate xy (N, 2),
    number of samples without a usable candidate)."""
    first, best, missing = [], [], 0
    for points, sample in zip(candidates, samples, strict=True):
        floor = [floor_point(p, sample["depth"], sample["intrinsics"], sample["cam_to_agent"]) for p in points]
        floor = [xy for xy in floor if xy is not None]
        if not floor:
            missing += 1
            first.append(MISS_XY)
            best.append(MISS_XY)
            continue
        first.append(floor[0])
        n = len(floor)
        hits = per_sample(
            torch.tensor(np.stack(floor)),
            torch.as_tensor(sample["target_xy"]).double().expand(n, 2),
            torch.as_tensor(sample["traversable"]).expand(n, *sample["traversable"].shape),
            grid,
        )
        best.append(floor[max(range(n), key=lambda k: _quality(hits, k))])
    return np.asarray(first, dtype=np.float64), np.asarray(best, dtype=np.float64), missing

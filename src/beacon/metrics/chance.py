"""Chance predictors and the chance levels of a split: what a model that ignores part of the input would score.

The predictors (each also a reference row of Table I, ``python -m beacon.eval baseline=NAME``):
``straight_ahead_points`` (the floor point straight ahead at the train split's median target distance,
:func:`median_train_distance`) and ``random_traversable_point`` (a uniformly random traversable cell, seeded).
The levels are their expected metrics on a split, computed exactly where that is possible:

- ``random_object`` (landmark samples): pick uniformly one of the targets the instruction's relation gives for the
  referable objects of the local area (the sample's ``alternatives``) — a model that reads the relation but not
  which object is meant. Expected hits, exactly.
- ``random_traversable``: a uniformly random traversable cell of the sample's map. Expected hits, exactly.
- ``straight_ahead``: the point straight ahead at the train split's median target distance.

Each block has the metric keys of :func:`beacon.metrics.navigation.summarise` (percent) and ``count``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from beacon.geometry import BEVGrid
from beacon.metrics.navigation import THRESHOLDS, per_sample, summarise, target_fields


def median_train_distance(train_records: list[dict]) -> float:
    """Median target distance (m) over the train split's records (from the manifest, no chunk read)."""
    if not train_records:
        raise ValueError("the train split has no records")
    return float(np.median([r["distance_m"] for r in train_records]))


def straight_ahead_points(count: int, distance_m: float) -> np.ndarray:
    """(count, 2): the point (distance_m, 0) for every sample."""
    return np.tile(np.array([[distance_m, 0.0]]), (count, 1))


def random_traversable_point(traversable: np.ndarray, grid: BEVGrid, rng: np.random.Generator) -> np.ndarray:
    """The centre of a uniformly random traversable cell of a (G, G) map (the grid centre when there is none)."""
    free = np.argwhere(traversable)
    if len(free) == 0:
        return np.zeros(2)
    cell = free[rng.integers(len(free))]
    return grid.cell_to_xy(torch.as_tensor(cell)).double().numpy()


def random_object_per_sample(result: dict[str, Any], grid: BEVGrid) -> tuple[list[int], dict[str, np.ndarray]]:
    """The landmark samples with ``alternatives`` (their indices) and, for each, the expected hit of guessing one of
    its alternatives at random: per metric key, the share (0–1, float arrays of len(rows)) of its alternatives that
    hit."""
    rows = [k for k, a in enumerate(result.get("alternatives") or []) if a]
    if not rows:
        return rows, {}
    owner = np.concatenate([[k] * len(result["alternatives"][k]) for k in rows])
    points = torch.tensor([p for k in rows for p in result["alternatives"][k]], dtype=torch.float64)
    index = torch.from_numpy(owner)
    hits = per_sample(points, result["target"][index], result["traversable"][index], grid)
    position = np.searchsorted(rows, owner)  # each alternative's row among ``rows`` (rows ascend)
    counts = np.bincount(position, minlength=len(rows))
    return rows, {
        k: np.bincount(position, weights=v.astype(np.float64), minlength=len(rows)) / counts for k, v in hits.items()
    }


def random_object(result: dict[str, Any], grid: BEVGrid) -> dict[str, float] | None:
    """Expected metrics of guessing one of each landmark sample's ``alternatives`` at random (None without any):
    the mean over each sample's alternatives, then over samples, so that every sample weighs the same."""
    rows, expected = random_object_per_sample(result, grid)
    if not rows:
        return None
    block = {k: float(100.0 * v.mean()) for k, v in expected.items()}
    return {**block, **_means(block), "count": len(rows)}


def random_traversable(result: dict[str, Any], grid: BEVGrid) -> dict[str, float]:
    """Expected metrics of a uniformly random traversable cell, sample by sample (samples with none are skipped)."""
    maps = result["traversable"].numpy().astype(bool)
    keep = maps.reshape(len(maps), -1).any(axis=1)
    maps, target = maps[keep], result["target"][keep].double()
    fields = target_fields(target, maps, grid)
    centres = grid.cell_to_xy(torch.stack(torch.meshgrid(*[torch.arange(grid.size)] * 2, indexing="ij"), -1))
    euclid = torch.linalg.vector_norm(centres[None].double() - target[:, None, None], dim=-1).numpy()
    free = maps.reshape(len(maps), -1).sum(axis=1)
    out: dict[str, float] = {"sir": 0.0}
    for t in THRESHOLDS:
        geo = 100.0 * float(np.mean(((fields <= t + 1e-6) & maps).reshape(len(maps), -1).sum(axis=1) / free))
        out[f"geo_acc@{t}"] = out[f"geo_acc_snap@{t}"] = geo
        out[f"euc_acc@{t}"] = 100.0 * float(np.mean(((euclid <= t + 1e-9) & maps).reshape(len(maps), -1).sum(1) / free))
    return {**out, **_means(out), "count": int(keep.sum())}


def straight_ahead(result: dict[str, Any], grid: BEVGrid, distance_m: float) -> dict[str, float]:
    """Metrics of the point (distance_m, 0) for every sample."""
    pred = torch.from_numpy(straight_ahead_points(len(result["target"]), distance_m)).float()
    return summarise(per_sample(pred, result["target"], result["traversable"], grid))


def _means(block: dict[str, float]) -> dict[str, float]:
    return {
        f"{n}_mean": float(np.mean([block[f"{n}@{t}"] for t in THRESHOLDS]))
        for n in ("geo_acc", "euc_acc", "geo_acc_snap")
    }


def chance_levels(result: dict[str, Any], grid: BEVGrid, straight_distance_m: float) -> dict[str, dict[str, float]]:
    """The three chance levels of a :func:`beacon.metrics.evaluation.predict`-style result (``random_object`` only
    when the split has landmark alternatives, i.e. a generator-4 dataset or newer)."""
    levels = {
        "random_traversable": random_traversable(result, grid),
        "straight_ahead": straight_ahead(result, grid, straight_distance_m),
    }
    guessed = random_object(result, grid)
    return {"random_object": guessed, **levels} if guessed is not None else levels

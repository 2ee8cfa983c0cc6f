"""Predictions of a baseline for a split: the reference predictors, or a JSONL file from an external model.

A JSONL line is one sample's prediction, in one of three forms:

    {"sample_id": "...", "pred_xy": [x, y]}                        a BEV point, agent-frame metres
    {"sample_id": "...", "view": 0, "points": [[u, v], ...]}       image points in that view, u, v in [0, 1]
    {"sample_id": "...", "view": 0, "answer": "[(0.41, 0.62)]"}    a raw RoboPoint / RoboRefer answer
    {"sample_id": "...", "answer": "2: [(0.41, 0.62)]"}            an all-views answer led by its image index

Image points go through :mod:`beacon.baselines.image_space` (first point scored, "best point" reported beside
it). A sample without a line, with a line that cannot be read, or with an answer that parses to no point is a
miss; all three are counted in ``metrics.json`` under ``baseline``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch

from beacon.baselines.answer_parser import parse_answer
from beacon.baselines.image_space import MISS_XY, ImagePoint, ImagePointPredictor, points_to_xy, run_predictor
from beacon.baselines.visible_floor_oracle import visible_floor_oracle
from beacon.geometry import BEVGrid
from beacon.metrics.chance import median_train_distance, random_traversable_point, straight_ahead_points
from beacon.metrics.evaluation import split_summaries
from beacon.metrics.navigation import per_sample

_VIEW_PREFIX = re.compile(r"\s*(?:image\s*)?(\d)\s*:")  # "2: [(0.4, 0.6)]" in all-views answers
REFERENCE = ("straight_ahead", "visible_floor_oracle", "random_traversable")
POINTERS = ("foundation_vlm",)  # image-space models built above this layer (beacon.foundation), scored by beacon.eval
NAMES = (*REFERENCE, "jsonl", *POINTERS)


def _summaries(pred: np.ndarray, samples: list[dict], grid: BEVGrid) -> dict[str, dict[str, float]]:
    hits = per_sample(
        torch.as_tensor(pred),
        torch.from_numpy(np.stack([s["target_xy"] for s in samples])),
        torch.from_numpy(np.stack([s["traversable"] for s in samples])),
        grid,
    )
    return split_summaries(hits, np.array([s["occluded"] for s in samples]))


def read_jsonl(path: str | Path) -> tuple[dict[str, dict], int]:
    """sample_id -> record, and the number of lines that could not be read (not JSON, or no sample_id)."""
    records, unreadable = {}, 0
    for line in Path(path).read_text().splitlines():
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            records[str(record["sample_id"])] = record
        except (json.JSONDecodeError, KeyError, TypeError):
            unreadable += 1
    return records, unreadable


def image_points(record: dict) -> list[ImagePoint] | None:
    """The record's image points (a JSONL line's form, above), [] when it has none usable, None when it is a BEV
    record."""
    if "pred_xy" in record:
        return None
    answer = record.get("answer")
    prefixed = _VIEW_PREFIX.match(answer) if isinstance(answer, str) else None
    try:
        view = int(record["view"]) if "view" in record else int(prefixed.group(1))
    except (AttributeError, TypeError, ValueError):
        return []
    if prefixed is not None:
        answer = answer[prefixed.end() :]
    if "points" in record:
        try:
            return [ImagePoint(view, float(u), float(v)) for u, v in record["points"]]
        except (TypeError, ValueError):
            return []
    return [ImagePoint(view, u, v) for u, v in parse_answer(answer).points]


def predictions(
    name: str, samples: list[dict], grid: BEVGrid, train_records: list[dict], options: dict[str, Any]
) -> tuple[np.ndarray, dict[str, Any]]:
    """Predicted points (N, 2) of baseline ``name`` for ``samples`` and the extra metrics.json block."""
    if name == "straight_ahead":
        distance = median_train_distance(train_records)
        return straight_ahead_points(len(samples), distance), {"baseline": {"name": name, "distance_m": distance}}
    if name == "random_traversable":
        rng = np.random.default_rng(int(options.get("seed", 0)))
        pred = np.stack([random_traversable_point(s["traversable"], grid, rng) for s in samples])
        return pred, {"baseline": {"name": name, "seed": int(options.get("seed", 0))}}
    if name == "visible_floor_oracle":
        first, _, missing = points_to_xy([visible_floor_oracle(s) for s in samples], samples, grid)
        return first, {"baseline": {"name": name, "missing": missing}}
    if name == "jsonl":
        return _from_jsonl(samples, grid, options)
    if name in POINTERS:
        raise ValueError(f"baseline={name} asks a model: python -m beacon.eval baseline={name} scores it")
    raise ValueError(f"unknown baseline {name!r}; available: {', '.join(NAMES)}")


def from_predictor(
    predictor: ImagePointPredictor, samples: list[dict], grid: BEVGrid, mode: str
) -> tuple[np.ndarray, dict[str, Any]]:
    """Predicted points (N, 2) of an image-space pointing model under ``mode`` (all_views / oracle_view), and the
    extra metrics.json block: the mode, the samples without a usable point, and the best-point diagnostic."""
    candidates = run_predictor(predictor, samples, mode)
    first, best, missing = points_to_xy(candidates, samples, grid)
    return first, {"baseline": {"mode": mode, "missing": missing, "best_point": _summaries(best, samples, grid)}}


def _from_jsonl(samples: list[dict], grid: BEVGrid, options: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]]:
    path = options.get("path")
    if not path:
        raise ValueError("baseline=jsonl needs baseline.path=FILE")
    records, unreadable = read_jsonl(path)
    known = {s["sample_id"] for s in samples}
    pred = np.tile(np.array([MISS_XY], dtype=np.float64), (len(samples), 1))
    image_rows, image_candidates, missing, unparsable = [], [], 0, 0
    for k, sample in enumerate(samples):
        record = records.get(sample["sample_id"])
        if record is None:
            missing += 1
            continue
        points = image_points(record)
        if points is None:
            try:
                pred[k] = [float(v) for v in record["pred_xy"]][:2]
            except (TypeError, ValueError):
                unparsable += 1
            continue
        if not points:
            unparsable += 1
        image_rows.append(k)
        image_candidates.append(points)
    block: dict[str, Any] = {
        "name": "jsonl",
        "path": str(path),
        "missing": missing,
        "unparsable": unparsable,
        "unreadable_lines": unreadable,
        "unknown_sample_ids": len(set(records) - known),
    }
    if image_rows:
        chosen = [samples[k] for k in image_rows]
        first, best, no_floor = points_to_xy(image_candidates, chosen, grid)
        pred[image_rows] = first
        best_all = pred.copy()
        best_all[image_rows] = best
        block["no_valid_floor_point"] = no_floor - unparsable
        block["best_point"] = _summaries(best_all, samples, grid)
    return pred, {"baseline": block}

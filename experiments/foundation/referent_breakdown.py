"""Where a referent model's landmark shortfall lies: finding the named object, or placing the target once found.

Splits a split's landmark samples (val unless ``--split``; ``--samples N`` takes N spread evenly over it) of a
``fusion=referent`` checkpoint four ways:

- **located**: the referent head's first slot within 1 m of the first named object (``referent.located``);
- **seen**: how many of the four views' pixels show the named object's category (the stored ``category`` map)
  on a surface within ``--radius`` metres (agent-frame x, y) of its centre: 0 means the views do not see it at all
  (an occluded or out-of-range referent), which no head can locate from the images;
- **twin in view**: whether the views show the named category farther than ``--radius`` from the named object (a
  same-category piece to tell apart), and of those, the samples whose head went to such a piece instead;
- **distance** from the agent to the named object's centre.

For each part it prints and writes the share of samples, how often the head located the object, and GeoAcc@1 m
and the GeoAcc mean over the three thresholds (docs/metrics.md). It splits the counterfactual swap too
(``follows_swap`` and ``moved``, docs/metrics.md) by whether the swapped instruction names other pieces of the
**same categories** — only the colour words then tell them apart — or another category::

    python experiments/foundation/referent_breakdown.py runs/<run>/stage2/checkpoints/last.ckpt --out FILE.json

``--split train --samples 1200`` measures the same on training samples, to tell a shortfall the model has on the
scenes it trained on from one it has only on new scenes.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Subset

from beacon.data.construction import CATEGORY_NAMES
from beacon.geometry import unproject_depth
from beacon.lit.checkpoint import stage2_and_split
from beacon.metrics.evaluation import predict, swap_moves
from beacon.metrics.located import located_hits
from beacon.metrics.navigation import THRESHOLDS, per_sample
from beacon.sim.procedural.catalogue import first_reference, named_categories

#: Bins of the seen-pixel count (lower edges): not seen, glimpsed, seen.
SEEN_BINS = (0, 1, 50, 200)
#: Bins of the agent's distance to the named object, metres.
DISTANCE_BINS_M = (0.0, 2.0, 3.5, 5.0, 10.0)


def spread(dataset, count: int) -> Subset:
    """``count`` samples of ``dataset`` spread evenly over it (the first and the last among them)."""
    if not 0 < count <= len(dataset):
        raise SystemExit(f"need 1..{len(dataset)} samples of the split, got {count}")
    return Subset(dataset, np.linspace(0, len(dataset) - 1, count).round().astype(int).tolist())


def named_category(instruction: str) -> int:
    """The stored ``category`` map's number (1-based, :data:`CATEGORY_NAMES`) of the first category the
    instruction names."""
    return CATEGORY_NAMES.index(first_reference(instruction)[0]) + 1


#: Samples loaded and unprojected together.
CHUNK = 32


def category_points(items: list[dict], centres: list, radius_m: float):
    """For loaded samples and their first named objects' centres (agent x, y): the views' points (B, V, H, W, 3)
    agent frame, whether each lies within ``radius_m`` of the centre (B, V, H, W), and whether it shows that object's
    category with valid depth (B, V, H, W)."""
    depth, intrinsics, cam_to_agent = (
        torch.from_numpy(np.stack([item[key] for item in items])) for key in ("depth", "intrinsics", "cam_to_agent")
    )
    points = unproject_depth(depth.float(), intrinsics, cam_to_agent)  # (B, V, H, W, 3)
    category = torch.from_numpy(np.stack([item["category"] for item in items])).long()  # (B, V, H, W)
    named = torch.tensor([named_category(item["instruction"]) for item in items])
    centre = torch.tensor(centres, dtype=points.dtype)  # (B, 2)
    near = torch.linalg.vector_norm(points[..., :2] - centre[:, None, None, None], dim=-1) <= radius_m
    return points, near, (category == named[:, None, None, None]) & (depth > 0)


def item_category_pixels(items: list[dict], centres: list, radius_m: float) -> tuple[list[int], list[int]]:
    """Per sample the number of pixels of the first named object's category within ``radius_m`` of its centre —
    the object seen — and farther than that (another piece of the same category in view); see
    :func:`category_points`."""
    _, near, shows = category_points(items, centres, radius_m)
    return (near & shows).flatten(1).sum(1).tolist(), (~near & shows).flatten(1).sum(1).tolist()


def twin_parts(
    dataset, rows: list[int], referred: list, located: torch.Tensor, radius_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(len(rows),) three times for the samples ``rows`` of ``dataset`` (loaded and unprojected once, ``CHUNK`` at a
    time): the pixels of the first named object's category within ``radius_m`` of its centre (the object seen), the
    pixels of that category farther than that (a same-category twin in view), and whether the ``located`` point
    (N, 2) agent x, y lies within ``radius_m`` of such a twin pixel — the head went to the twin."""
    seen: list[int] = []
    beyond: list[int] = []
    at_twin: list[bool] = []
    for start in range(0, len(rows), CHUNK):
        chunk = rows[start : start + CHUNK]
        points, near, shows = category_points([dataset[k] for k in chunk], [referred[k][0] for k in chunk], radius_m)
        twin = ~near & shows
        spot = located[chunk].to(points.dtype)  # (B, 2)
        close = torch.linalg.vector_norm(points[..., :2] - spot[:, None, None, None], dim=-1) <= radius_m
        seen += (near & shows).flatten(1).sum(1).tolist()
        beyond += twin.flatten(1).sum(1).tolist()
        at_twin += (close & twin).flatten(1).any(1).tolist()
    return np.asarray(seen), np.asarray(beyond), np.asarray(at_twin, dtype=bool)


def swap_same_category(dataset, rows: list[int]) -> np.ndarray:
    """(len(rows),) bool: whether the counterfactual of sample ``rows[k]`` of ``dataset`` names the same categories
    as its instruction, in the same order (:func:`named_categories`; both objects of a "between"), so that only the
    colour words tell the objects apart (the wording of the relation may differ)."""
    same = []
    for k in rows:
        item = dataset[k]
        same.append(named_categories(item["instruction"]) == named_categories(item["counterfactual"]["instruction"]))
    return np.asarray(same, dtype=bool)


def swap_summary(mask: np.ndarray, followed: np.ndarray, moved: np.ndarray) -> dict[str, float]:
    """Count of the swapped samples in ``mask`` and their ``follows_swap`` and ``moved`` percentages."""
    n = int(mask.sum())
    if n == 0:
        return {"count": 0}
    return {
        "count": n,
        "follows_swap": 100.0 * float(followed[mask].mean()),
        "moved": 100.0 * float(moved[mask].mean()),
    }


def summary(mask: np.ndarray, located: np.ndarray, hits: dict[str, np.ndarray]) -> dict[str, float]:
    """Share of the landmark samples in ``mask``, and their located and GeoAcc percentages."""
    n = int(mask.sum())
    if n == 0:
        return {"count": 0}
    geo = np.stack([hits[f"geo_acc@{t}"][mask] for t in THRESHOLDS])
    return {
        "count": n,
        "located": 100.0 * float(located[mask].mean()),
        "geo_acc@1.0": 100.0 * float(hits["geo_acc@1.0"][mask].mean()),
        "geo_acc_mean": 100.0 * float(geo.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--radius", type=float, default=1.0)
    parser.add_argument("--split", default="val")
    parser.add_argument("--samples", type=int, help="this many samples spread evenly over the split (default: all)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    module, dataset = stage2_and_split(args.checkpoint, args.data, args.split)
    if args.samples is not None:
        dataset = spread(dataset, args.samples)
    result = predict(module.model, dataset)
    referred = result["referred_xy"]
    rows, within = located_hits(result["located"], referred, 1.0)  # the samples that name an object: landmark
    located = within.numpy()
    hits = per_sample(result["pred"][rows], result["target"][rows], result["traversable"][rows], module.grid)
    seen, twin_pixels, at_twin = twin_parts(dataset, rows, referred, result["located"], args.radius)
    twin = twin_pixels > 0
    went_to_twin = at_twin & ~located
    everything = np.ones(len(rows), dtype=bool)
    report: dict[str, object] = {
        "checkpoint": str(args.checkpoint),
        "split": args.split,
        "samples": len(dataset),
        "radius_m": args.radius,
        "landmark": summary(everything, located, hits),
        "located": summary(located, located, hits),
        "not_located": summary(~located, located, hits),
    }
    edges = (*SEEN_BINS, np.inf)
    for low, high in itertools.pairwise(edges):
        name = f"seen_{low}" if high == low + 1 else f"seen_{low}_to_{high if np.isfinite(high) else 'more'}"
        part = (seen >= low) & (seen < high)
        report[name] = summary(part, located, hits)
        report[name + "_located"] = summary(part & located, located, hits)
    report["twin_in_view"] = summary(twin, located, hits)
    report["twin_in_view_on_twin"] = summary(twin & went_to_twin, located, hits)
    report["no_twin_in_view"] = summary(~twin, located, hits)
    swapped = [k for k in rows if torch.isfinite(result["swap_target"][k, 0])]
    followed, moved = (
        t.numpy()
        for t in swap_moves(
            result["pred"][swapped], result["swap_pred"][swapped], result["swap_target"][swapped], module.grid.cell_m
        )
    )
    same = swap_same_category(dataset, swapped)
    report["swap_same_category"] = swap_summary(same, followed, moved)
    report["swap_other_category"] = swap_summary(~same, followed, moved)
    distance = np.array([np.hypot(*referred[k][0]) for k in rows])
    for low, high in itertools.pairwise(DISTANCE_BINS_M):
        report[f"distance_{low:g}_to_{high:g}_m"] = summary((distance >= low) & (distance < high), located, hits)
    for key, value in report.items():
        print(key, value)
    if args.out:
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()

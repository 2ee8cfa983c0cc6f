"""A difficulty ladder on the landmark samples: where a checkpoint beats, or falls below, the random object's chance.

Every val landmark sample is binned along seven axes of what makes a reference easy or hard; in each bin the
checkpoint's GeoAcc (the mean over the three thresholds, docs/metrics.md) stands beside the random-object chance of
the same samples (:func:`beacon.metrics.chance.random_object_per_sample`: one of the instruction's ``alternatives``
picked at random — a model that reads the relation but not which object is meant) and, where the split has the
corrupted-reference probe, the checkpoint's own GeoAcc when the reference names an absent object (``absent``: how
much of the bin's figure the reference itself earns):

- **choices**: how many alternatives the relation gives (the referable objects of the local area, or their pairs
  for "between"); with few, the chance is nearly what placing the relation about any of them gives;
- **phrase**: whether the reference names a colour ("the black chair") or the category alone ("the chair", said
  only when the category is unique in the local area);
- **twin in view**: whether the views show the named category anywhere farther than ``--radius`` from the named
  object's centre (a same-category piece to tell apart, or none);
- **seen**: how many of the views' pixels show the named object (its category within ``--radius`` of its centre,
  experiments/foundation/referent_breakdown.py): its size on the images and its occlusion together;
- **distance** from the agent to the named object's centre;
- **relation**;
- **region**: how much of the oracle 1 m geodesic disc about the target the supervised region covers (the
  traversability estimate's share, docs/data.md) — how well Stage 2 was shown such targets.

For "between" the first named object is the one binned. Writes a JSON and a picture of the bars::

    python experiments/foundation/landmark_ladder.py runs/<run>/stage2/checkpoints/last.ckpt --out FILE.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import torch

from beacon.lit.checkpoint import stage2_and_split
from beacon.metrics.chance import random_object_per_sample
from beacon.metrics.evaluation import predict
from beacon.metrics.navigation import THRESHOLDS, per_sample, target_fields
from beacon.sim.procedural.catalogue import first_reference

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the breakdown beside this script
from referent_breakdown import CHUNK, DISTANCE_BINS_M, SEEN_BINS, item_category_pixels

#: Bins of the number of alternatives (lower edges).
CHOICE_BINS = (1, 4, 7)
#: Bins of the supervised region's share of the oracle 1 m geodesic disc (lower edges).
COVERAGE_BINS = (0.0, 0.15, 0.5, 0.8)


def names_colour(instruction: str) -> bool:
    """Whether the first reference of a landmark instruction names a colour: the word before its category."""
    return first_reference(instruction)[1] is not None


def region_coverage(sample: dict, grid) -> float:
    """The share (0–1) of the traversable cells within 1 m geodesic of a sample's target (its oracle map) that its
    supervised ``region_mask`` covers."""
    maps = np.asarray(sample["traversable"], dtype=bool)[None]
    field = target_fields(torch.as_tensor(sample["target_xy"], dtype=torch.float64)[None], maps, grid)[0]
    disc = (field <= 1.0 + 1e-6) & maps[0]
    return float((np.asarray(sample["region_mask"], dtype=bool) & disc).sum() / max(int(disc.sum()), 1))


def geo_mean(hits: dict[str, np.ndarray]) -> np.ndarray:
    """(N,) per sample the mean over the GeoAcc thresholds (0–1) of bool or expected hits."""
    return np.mean([np.asarray(hits[f"geo_acc@{t}"], dtype=np.float64) for t in THRESHOLDS], axis=0)


def binned(values: np.ndarray, edges: tuple, unit: str = "") -> list[tuple[str, np.ndarray]]:
    """(label, mask) per bin of ``values`` between consecutive lower ``edges``, the last bin open-ended; whole-number
    edges are labelled inclusively ("2–3" for 2 ≤ v < 4)."""
    whole = all(isinstance(edge, int) for edge in edges)
    out = []
    for low, high in itertools.pairwise((*edges, np.inf)):
        if np.isinf(high):
            label = f"≥ {low:g}{unit}"
        elif whole:
            label = f"{low}{unit}" if high == low + 1 else f"{low}–{high - 1}{unit}"
        else:
            label = f"{low:g}–{high:g}{unit}"
        out.append((label, (values >= low) & (values < high)))
    return out


def rung(mask: np.ndarray, model: np.ndarray, chance: np.ndarray, absent: np.ndarray | None = None) -> dict:
    """A bin's count, the model's and the chance's GeoAcc mean (percent) and their difference; with ``absent`` (the
    model's per-sample GeoAcc when the reference names an absent object, NaN where there is no such probe) also its
    mean over the bin's probed samples (``absent``) and their count."""
    n = int(mask.sum())
    if n == 0:
        return {"count": 0}
    ours, level = 100.0 * float(model[mask].mean()), 100.0 * float(chance[mask].mean())
    out = {"count": n, "model": round(ours, 2), "chance": round(level, 2), "difference": round(ours - level, 2)}
    probed = mask & np.isfinite(absent) if absent is not None else np.zeros_like(mask)
    if probed.any():
        out.update(absent=round(100.0 * float(absent[probed].mean()), 2), absent_count=int(probed.sum()))
    return out


def ladder(result: dict, dataset, grid, radius_m: float) -> dict[str, dict[str, dict[str, float]]]:
    """{axis: {bin label: :func:`rung`}} over the landmark samples of a :func:`predict` result on ``dataset``."""
    with_alternatives, expected = random_object_per_sample(result, grid)
    picked = [i for i, k in enumerate(with_alternatives) if result["family"][k] == "landmark"]
    if not picked:
        raise ValueError("the split has no landmark samples with alternatives (a generator-4 dataset or newer)")
    rows = [with_alternatives[i] for i in picked]
    chance = geo_mean(expected)[picked]
    model = geo_mean(per_sample(result["pred"][rows], result["target"][rows], result["traversable"][rows], grid))
    absent = np.full(len(rows), np.nan)
    if "corrupted_pred" in result:
        probed = [i for i, k in enumerate(rows) if torch.isfinite(result["corrupted_pred"][k]).all()]
        index = [rows[i] for i in probed]
        if probed:
            hits = per_sample(
                result["corrupted_pred"][index], result["target"][index], result["traversable"][index], grid
            )
            absent[probed] = geo_mean(hits)
    referred = result["referred_xy"]
    near, far, coverage = [], [], []
    for start in range(0, len(rows), CHUNK):  # each sample loaded once for its pixels and its region
        chunk = rows[start : start + CHUNK]
        items = [dataset[k] for k in chunk]
        seen, beyond = item_category_pixels(items, [referred[k][0] for k in chunk], radius_m)
        near, far = near + seen, far + beyond
        coverage += [region_coverage(item, grid) for item in items]
    near, far, coverage = np.asarray(near), np.asarray(far), np.asarray(coverage)
    distance = np.array([np.hypot(*referred[k][0]) for k in rows])
    choices = np.array([len(result["alternatives"][k]) for k in rows])
    colour = np.array([names_colour(result["instruction"][k]) for k in rows])
    relations = np.array([result["relation"][k] for k in rows])
    axes = {
        "all": [("landmark", np.ones(len(rows), dtype=bool))],
        "choices": binned(choices, CHOICE_BINS),
        "phrase": [("category alone", ~colour), ("colour + category", colour)],
        "twin in view": [("none", far == 0), ("one or more", far > 0)],
        "seen": binned(near, SEEN_BINS, " px"),
        "distance": binned(distance, DISTANCE_BINS_M[:-1], " m"),
        "relation": [(r, relations == r) for r in sorted(set(relations))],
        "region": binned(coverage, COVERAGE_BINS),
    }
    return {axis: {label: rung(mask, model, chance, absent) for label, mask in bins} for axis, bins in axes.items()}


def draw(report: dict, path: Path, title: str) -> None:
    """One panel per axis: the model's and the chance's GeoAcc per bin, the bin's count under its label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [a for a in report if a != "all"]
    columns = 4
    figure, grid = plt.subplots(-(-len(axes) // columns), columns, figsize=(14, 7), sharey=True, squeeze=False)
    panels = grid.ravel()
    for panel in panels[len(axes) :]:
        panel.axis("off")
    for panel, axis in zip(panels, axes, strict=False):
        bins = {label: r for label, r in report[axis].items() if r["count"]}
        x = np.arange(len(bins))
        panel.bar(x - 0.27, [r["model"] for r in bins.values()], 0.27, label="model", color="tab:blue")
        panel.bar(
            x, [r.get("absent", np.nan) for r in bins.values()], 0.27, label="absent reference", color="tab:orange"
        )
        panel.bar(x + 0.27, [r["chance"] for r in bins.values()], 0.27, label="random object", color="tab:gray")
        panel.set_xticks(x, [f"{label}\n(n={r['count']})" for label, r in bins.items()], fontsize=7, rotation=20)
        panel.set_title(axis, fontsize=9)
    for row in grid:
        row[0].set_ylabel("landmark GeoAcc mean (%)")
    panels[0].legend(fontsize=7)
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--radius", type=float, default=1.0, help="metres about the named object's centre")
    parser.add_argument("--out", type=Path, required=True, help="the JSON; the picture beside it as .png")
    args = parser.parse_args()
    module, dataset = stage2_and_split(args.checkpoint, args.data, "val")
    report = ladder(predict(module.model, dataset), dataset, module.grid, args.radius)
    for axis, bins in report.items():
        for label, r in bins.items():
            print(f"{axis:>13} | {label:>18} | {json.dumps(r)}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"checkpoint": str(args.checkpoint), "radius_m": args.radius, **report}, indent=1))
    draw(report, args.out.with_suffix(".png"), str(args.checkpoint))


if __name__ == "__main__":
    main()

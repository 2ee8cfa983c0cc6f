"""Evaluating a model on a split: predictions, the navigation metrics (full set and occluded subset) and a table,
written into a run folder. Used at the end of ``beacon.train`` and by ``beacon.eval``, which then draw the
best / median / worst cases (:mod:`beacon.viz.cases`) from the result returned here.

Writes ``metrics.json`` (``{"val": {...}, "val_occluded": {...}, "by_family": {...}, "by_relation": {...},
"swap": {...}, "corrupted": {...}, "chance": {...}, "provenance": {...}}``: metrics in percent plus the sample
count, broken down per instruction family and relation; the counterfactual-swap and corrupted-reference tests of
whether the model reads the reference; the chance levels of the split (docs/metrics.md)),
``eval/predictions.jsonl`` (``sample_id``, ``pred_xy``, ``target_xy``, ``occluded``) and ``eval/table.md``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.progress import track
from torch.utils.data import DataLoader, Subset

from beacon.data.datamodule import collate
from beacon.data.store import SplitDataset, manifest_fingerprint, read_manifest
from beacon.distributed import rank_and_world
from beacon.geometry import BEVGrid
from beacon.metrics.chance import chance_levels, median_train_distance
from beacon.metrics.located import located_share, located_xy
from beacon.metrics.navigation import PROTOCOL_VERSION, per_sample, summarise

TABLE_KEYS = ("geo_acc_mean", "euc_acc_mean", "sir", "geo_acc_snap_mean")


def _sha(path: Path | None) -> str | None:
    if path is None or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def provenance(
    model_config: dict, data_root: Path, checkpoint: Path | None = None, *, commit: str | None
) -> dict[str, Any]:
    """Where a result came from; ``commit`` is :func:`beacon.provenance.git_commit` as the producing process found
    the source when it started (a training run's code is the code it loaded, not what the checkout holds at its end)."""
    config_hash = hashlib.sha256(json.dumps(model_config, sort_keys=True, default=str).encode()).hexdigest()[:16]
    return {
        "git_commit": commit,
        "config_hash": config_hash,
        "checkpoint_hash": _sha(checkpoint),
        "data_manifest_hash": manifest_fingerprint(data_root),
        "protocol_version": PROTOCOL_VERSION,
    }


_TENSORS = (
    "pred",
    "target",
    "traversable",
    "occluded",
    "index",
    "swap_pred",
    "swap_target",
    "corrupted_pred",
    "located",
)
_LISTS = ("sample_id", "instruction", "family", "relation", "occlusion_cause", "alternatives", "referred_xy")


@torch.no_grad()
def predict(model, dataset: SplitDataset, batch_size: int = 16) -> dict[str, Any]:
    """Run the model over a split: predicted and target points (N, 2), maps (N, G, G), occlusion flags, ids.

    Under torch.distributed (DDP) each rank predicts every world-size-th sample and the parts are gathered onto
    every rank, so all ranks return the whole split in its order — the same result as one process.
    """
    model.eval()
    rank, world = rank_and_world()
    shard = Subset(dataset, range(rank, len(dataset), world))
    loader = DataLoader(shard, batch_size=batch_size, shuffle=False, collate_fn=collate)
    columns: dict[str, list] = {key: [] for key in (*_TENSORS, *_LISTS)}
    description = f"evaluating {len(shard)} samples" + (f" on each of {world} ranks" if world > 1 else "")
    for batch in track(loader, description=description, transient=True, disable=rank != 0):
        output = model(batch)
        columns["pred"].append(model.predict_xy(output).float())
        columns["target"].append(batch["target_xy"])
        columns["located"].append(_located(output.head, len(batch["instruction"])))
        bev = getattr(output, "bev", None)
        columns["swap_pred"].append(_reasked(model, batch, bev, "counterfactual"))
        columns["swap_target"].append(_probe_targets(batch["counterfactual"]))
        columns["corrupted_pred"].append(_reasked(model, batch, bev, "corrupted"))
        for key in ("traversable", "occluded", "index"):
            columns[key].append(batch[key])
        for key in _LISTS:
            columns[key] += batch[key]
    part = {key: torch.cat(columns[key]) if key in _TENSORS else columns[key] for key in columns}
    if world == 1:
        return part
    parts: list[Any] = [None] * world
    torch.distributed.all_gather_object(parts, part)
    merged = {
        key: torch.cat([p[key] for p in parts]) if key in _TENSORS else [x for p in parts for x in p[key]]
        for key in part
    }
    order = torch.argsort(merged["index"])
    return {
        key: value[order] if key in _TENSORS else [value[i] for i in order.tolist()] for key, value in merged.items()
    }


def _reasked(model, batch: dict, bev: torch.Tensor | None, probe: str) -> torch.Tensor:
    """Predictions (B, 2) with each sample's instruction replaced by ``batch[probe][k]["instruction"]`` (the same
    views: ``counterfactual`` asks about another object, ``corrupted`` names an absent one); NaN rows for samples
    without that probe. ``bev``: the batch's F_BEV, reused (it does not depend on the instruction)."""
    probes = batch.get(probe) or [None] * len(batch["instruction"])
    pred = torch.full((len(probes), 2), float("nan"))
    rows = [k for k, c in enumerate(probes) if c]
    if rows:
        index = torch.tensor(rows)
        sub = {key: _take(value, rows, index) for key, value in batch.items()}
        sub["instruction"] = [probes[k]["instruction"] for k in rows]
        output = model(sub, bev=bev[index]) if bev is not None else model(sub)
        pred[index] = model.predict_xy(output).float().cpu()
    return pred


def _located(head_output, count: int) -> torch.Tensor:
    """(B, 2) where the fusion locates the first referent slot (NaN rows when it locates none)."""
    referent = getattr(head_output, "referent", None)
    if referent is None:
        return torch.full((count, 2), float("nan"))
    return located_xy(referent)[:, 0].float().cpu()


def referent_diagnostic(result: dict[str, Any], radius_m: float = 1.0) -> dict[str, Any]:
    """For a fusion that locates referents: how often its first slot lies within ``radius_m`` of the first object
    the instruction names (landmark samples of a ``procedural-5`` dataset or newer); {} otherwise."""
    referred = result.get("referred_xy") or []
    rows = [k for k, points in enumerate(referred) if points]
    if not rows or not torch.isfinite(result["located"][rows]).all():
        return {}
    return {"count": len(rows), "radius_m": radius_m, "located": located_share(result["located"], referred, radius_m)}


def _probe_targets(probes: list[dict | None]) -> torch.Tensor:
    """(B, 2) the probes' own targets (NaN rows where a sample has none)."""
    return torch.tensor([p["target_xy"] if p else [float("nan")] * 2 for p in probes], dtype=torch.float32)


def _take(value, rows: list[int], index: torch.Tensor):
    """The batch entry ``value`` restricted to ``rows`` (tensors and lists; anything else as is)."""
    if isinstance(value, torch.Tensor):
        return value[index]
    if isinstance(value, list):
        return [value[k] for k in rows]
    return value


def swap_moves(
    before: torch.Tensor, after: torch.Tensor, new_target: torch.Tensor, cell_m: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Predictions before and after the instruction was swapped and the swap's target, (N, 2) metres each ->
    (N,) bool twice: the prediction moved at least one cell closer to the new target (followed the swap), and it
    moved at least one cell at all."""
    toward = torch.linalg.vector_norm(before - new_target, dim=1) - torch.linalg.vector_norm(after - new_target, dim=1)
    moved = torch.linalg.vector_norm(after - before, dim=1)
    return toward >= cell_m - 1e-6, moved >= cell_m - 1e-6


def swap_diagnostic(result: dict[str, Any], grid: BEVGrid) -> dict[str, Any]:
    """The counterfactual-swap test over the samples that have a counterfactual (landmark references):
    ``follows_swap``, the percentage whose prediction moved at least one grid cell closer to the new target when
    the instruction was swapped; ``moved``, the percentage whose prediction moved at least one cell at all; and
    the metrics under the original and the swapped instruction, each against its own target."""
    rows = torch.isfinite(result["swap_target"][:, 0])
    count = int(rows.sum())
    if count == 0:
        return {"count": 0}
    pred, original, new = result["swap_pred"][rows], result["target"][rows], result["swap_target"][rows]
    followed, moved = swap_moves(result["pred"][rows], pred, new, grid.cell_m)
    traversable = result["traversable"][rows]
    return {
        "count": count,
        "follows_swap": float(100.0 * followed.float().mean()),
        "moved": float(100.0 * moved.float().mean()),
        "original": summarise(per_sample(result["pred"][rows], original, traversable, grid)),
        "swapped": summarise(per_sample(pred, new, traversable, grid)),
    }


def corrupted_diagnostic(result: dict[str, Any], grid: BEVGrid) -> dict[str, Any]:
    """The corrupted-reference test over the samples that have one (landmark references): the metrics with the
    original instruction and with its referring words replaced by a colour and category absent from the scene,
    both against the original target; ``drop`` is the fall in geo_acc_mean (points; a model that reads the
    reference loses its target, one that ignores it does not), ``moved`` the percentage of predictions that moved
    at least one cell."""
    rows = torch.isfinite(result["corrupted_pred"][:, 0])
    count = int(rows.sum())
    if count == 0:
        return {"count": 0}
    target, traversable = result["target"][rows], result["traversable"][rows]
    original = summarise(per_sample(result["pred"][rows], target, traversable, grid))
    corrupted = summarise(per_sample(result["corrupted_pred"][rows], target, traversable, grid))
    moved = torch.linalg.vector_norm(result["corrupted_pred"][rows] - result["pred"][rows], dim=1) >= grid.cell_m - 1e-6
    return {
        "count": count,
        "drop": original["geo_acc_mean"] - corrupted["geo_acc_mean"],
        "moved": float(100.0 * moved.float().mean()),
        "original": original,
        "corrupted": corrupted,
    }


def straight_distance_m(dataset: SplitDataset) -> float:
    """The straight-ahead chance level's distance: the train split's median target distance (from the manifest;
    the evaluated split's own when the dataset has no train split)."""
    splits = read_manifest(dataset.root)["splits"]
    records = [r for o in splits.get("train", dataset.info)["observations"] for r in o["summary"]]
    return median_train_distance(records or dataset.records())


def split_summaries(hits: dict[str, np.ndarray], occluded: np.ndarray) -> dict[str, dict[str, float]]:
    """``val`` (every sample) and ``val_occluded`` (the occluded-target subset) metric blocks of per-sample hits."""
    return {"val": summarise(hits), "val_occluded": summarise({k: v[occluded] for k, v in hits.items()})}


def _breakdown(hits: dict[str, np.ndarray], labels: list[str]) -> dict[str, dict[str, float]]:
    """The metrics of each group of samples sharing a label (instruction family, relation, occlusion cause)."""
    labels_array = np.array(labels)
    return {label: summarise({k: v[labels_array == label] for k, v in hits.items()}) for label in sorted(set(labels))}


def table(metrics: dict[str, dict]) -> str:
    header = "| subset | n | " + " | ".join(TABLE_KEYS) + " |"
    lines = [header, "|---|---:|" + "---:|" * len(TABLE_KEYS)]
    for subset in ("val", "val_occluded"):
        m = metrics[subset]
        lines.append(f"| {subset} | {m['count']} | " + " | ".join(f"{m[k]:.2f}" for k in TABLE_KEYS) + " |")
    families = metrics.get("by_family", {})
    if families:
        lines.append(
            "\ngeo_acc_mean by instruction family: "
            + "   ".join(f"{name} {block['geo_acc_mean']:.1f} (n={block['count']})" for name, block in families.items())
        )
    swap = metrics.get("swap", {})
    if swap.get("count"):
        lines.append(
            f"counterfactual swap ({swap['count']} landmark samples): follows_swap {swap['follows_swap']:.1f}%, "
            f"moved {swap['moved']:.1f}%, "
            f"geo_acc_mean {swap['original']['geo_acc_mean']:.2f} with the original instruction, "
            f"{swap['swapped']['geo_acc_mean']:.2f} with the swapped one (against its new target)"
        )
    corrupted = metrics.get("corrupted", {})
    if corrupted.get("count"):
        lines.append(
            f"corrupted reference ({corrupted['count']} landmark samples, an absent colour and category): "
            f"geo_acc_mean {corrupted['original']['geo_acc_mean']:.2f} -> {corrupted['corrupted']['geo_acc_mean']:.2f} "
            f"(drop {corrupted['drop']:.1f} points), moved {corrupted['moved']:.1f}%"
        )
    referent = metrics.get("referent", {})
    if referent.get("count"):
        lines.append(
            f"referent ({referent['count']} landmark samples): the fusion locates the named object within "
            f"{referent['radius_m']:g} m in {referent['located']:.1f}%"
        )
    chance = metrics.get("chance", {})
    if chance:
        lines.append(
            "chance levels (geo_acc_mean): "
            + ", ".join(f"{name} {block['geo_acc_mean']:.2f} (n={block['count']})" for name, block in chance.items())
        )
    return "\n".join(lines)


def evaluate(
    model, dataset: SplitDataset, out_dir: str | Path, provenance_info: dict[str, Any], batch_size: int = 16
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Evaluate and write the run's evaluation files; returns the metrics.json content and the :func:`predict`
    result.

    Under DDP every rank predicts its share and gets the metrics; global rank 0 alone writes the files.
    """
    result = predict(model, dataset, batch_size)
    return write_evaluation(result, dataset, out_dir, provenance_info, write=rank_and_world()[0] == 0), result


def points_result(samples: list[dict], pred_xy: np.ndarray) -> dict[str, Any]:
    """The :func:`predict`-style result of given predicted points (N, 2) for ``samples`` (a whole split, in order)."""
    if len(pred_xy) != len(samples):
        raise ValueError(f"{len(pred_xy)} predictions for {len(samples)} samples")
    return {
        "pred": torch.as_tensor(np.asarray(pred_xy), dtype=torch.float32),
        "target": torch.from_numpy(np.stack([s["target_xy"] for s in samples])),
        "traversable": torch.from_numpy(np.stack([s["traversable"] for s in samples])),
        "occluded": torch.tensor([s["occluded"] for s in samples]),
        "index": torch.arange(len(samples)),
        **{key: [s.get(key) for s in samples] for key in _LISTS},
    }


def write_evaluation(
    result: dict[str, Any],
    dataset: SplitDataset,
    out_dir: str | Path,
    provenance_info: dict[str, Any],
    extra: dict[str, Any] | None = None,
    write: bool = True,
) -> dict[str, Any]:
    """Score a :func:`predict`-style result and write ``metrics.json`` (plus ``extra`` blocks) and ``eval/``."""
    out = Path(out_dir)
    grid = BEVGrid(dataset.grid["extent_m"], dataset.grid["cell_m"])
    hits = per_sample(result["pred"], result["target"], result["traversable"], grid)
    occluded = result["occluded"].numpy()
    referent = referent_diagnostic(result) if "located" in result else {}
    metrics = {
        **split_summaries(hits, occluded),
        "by_family": _breakdown(hits, result["family"]),
        "by_relation": _breakdown(hits, result["relation"]),
        "by_occlusion_cause": _breakdown(
            {k: v[occluded] for k, v in hits.items()}, list(np.array(result["occlusion_cause"])[occluded])
        ),
        **({"swap": swap_diagnostic(result, grid)} if "swap_pred" in result else {}),
        **({"corrupted": corrupted_diagnostic(result, grid)} if "corrupted_pred" in result else {}),
        **({"referent": referent} if referent else {}),
        "chance": chance_levels(result, grid, straight_distance_m(dataset)),
        **(extra or {}),
        "provenance": provenance_info,
    }
    if not write:
        return metrics
    (out / "eval").mkdir(parents=True, exist_ok=True)
    with open(out / "eval" / "predictions.jsonl", "w") as handle:
        for k, sample_id in enumerate(result["sample_id"]):
            record = {
                "sample_id": sample_id,
                "pred_xy": result["pred"][k].tolist(),
                "target_xy": result["target"][k].tolist(),
                "occluded": bool(occluded[k]),
            }
            handle.write(json.dumps(record) + "\n")
    (out / "eval" / "table.md").write_text(table(metrics) + "\n")
    temporary = out / ".metrics.json.tmp"
    temporary.write_text(json.dumps(metrics, indent=1))
    temporary.replace(out / "metrics.json")
    return metrics

"""``python -m beacon.report dir=SWEEP_DIR [out=DIR]``: a sweep's jobs as the paper's Tables I–III.

Every job folder under ``dir`` with a ``metrics.json`` and a ``config.yaml`` is one (row, seed); the row is the
ablation name, or the experiment name for ``ablation_name: none``. Each metric is the mean over seeds with a 95%
interval that stays inside the metric's bounds (:mod:`beacon.intervals`), and the paper's number
(:data:`beacon.findings.PAPER`) beside it where the paper reports one. A row's jobs must be one recipe over distinct
seeds (:func:`check_rows` refuses two runs of one seed, or jobs whose configs differ in more than the seed and
where they ran); seeds evaluated on different datasets are pooled but named under the table. Writes
``results.md``, ``results.csv``, ``results.tex`` and ``results.json`` (keyed by row name) into ``out``, else
``hydra.run.dir`` when given, else ``dir``. A Hydra app (conf/report.yaml, :func:`beacon.config.command`).
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from omegaconf import DictConfig

from beacon import findings, intervals
from beacon.cli import output_dir
from beacon.config import command
from beacon.data.builder import WHERE_AND_HOW_FAST
from beacon.lit.stage1_reuse import LOADER_SPEED_ONLY, TRAINER_DISPLAY_ONLY

SUBSETS = ("val", "val_occluded")
COLUMNS = ("geo_acc_mean", "euc_acc_mean", "sir", "geo_acc_snap_mean")

TABLES = {
    "Table I — main comparison": (
        "random_traversable",
        "straight_ahead",
        "visible_floor_oracle",
        "vlm_point_head",
        "full",
        "full_second",
        "full_xattn",
        "full_referent",
        "full_referent_rgb",
    ),
    "Table II — Ego-Aligned VLM and BEV-space ablations": (
        "no_stage1_no_3dpe",
        "no_3dpe",
        "no_stage1",
        "no_bev",
        "no_bev_output",
        "no_bev_encoder",
        "full",
    ),
    "Table III — F_BEV components": ("img_only", "geom_only", "no_gate", "full"),
}


#: Config keys (dotted; one ending in a dot names a whole subtree) that say where a job ran, how it logged and how
#: fast it loaded, not what it trained: the only keys besides ``seed`` in which a row's jobs may differ.
NOT_RECIPE = (
    "seed",
    "run_name",
    "ckpt_path",
    "stage1_reuse",
    "paths.",
    "logger.",
    "checkpoint.",
    "train_images.",
    *(f"trainer.{key}" for key in TRAINER_DISPLAY_ONLY),
    *(f"data.{key}" for key in WHERE_AND_HOW_FAST),
    *(f"data.loader.{key}" for key in LOADER_SPEED_ONLY),
)


def recipe(config: dict[str, Any]) -> dict[str, Any]:
    """A job's config as dotted keys -> values, without :data:`NOT_RECIPE`: what the seeds of one row share."""
    flat: dict[str, Any] = {}

    def walk(node: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                flat[f"{prefix}{key}"] = value

    walk(config, "")
    return {key: value for key, value in flat.items() if not _not_recipe(key)}


def _not_recipe(key: str) -> bool:
    return any(key == name or (name.endswith(".") and key.startswith(name)) for name in NOT_RECIPE)


def check_rows(rows: dict[str, list[dict[str, Any]]]) -> None:
    """Refuse (SystemExit naming the row, the folders and the keys) a row with one seed in two jobs — two runs of
    one seed are not two seeds — or trained jobs whose :func:`recipe` differs, which are not seeds of one row."""
    for row, jobs in rows.items():
        by_seed: dict[Any, list[str]] = defaultdict(list)
        for job in jobs:
            by_seed[job["seed"]].append(job["folder"])
        repeated = {seed: folders for seed, folders in by_seed.items() if len(folders) > 1}
        if repeated:
            seed, folders = next(iter(repeated.items()))
            raise SystemExit(
                f"row {row!r}: seed {seed} is in {len(folders)} jobs ({', '.join(folders)}); two runs of one seed are "
                "not two seeds: keep one, or give the other its own experiment_name"
            )
        recipes = [(job["folder"], job["recipe"]) for job in jobs if "recipe" in job]
        keys = sorted(set().union(*(r for _, r in recipes))) if recipes else []
        absent = "<absent>"
        differing = [k for k in keys if len({json.dumps(r.get(k, absent), default=str) for _, r in recipes}) > 1]
        if differing:
            shown = "; ".join(
                f"{k}: " + ", ".join(f"{r.get(k, absent)} in {folder}" for folder, r in recipes) for k in differing[:4]
            )
            more = f" and {len(differing) - 4} more" if len(differing) > 4 else ""
            raise SystemExit(
                f"row {row!r}: its jobs are not one recipe, their configs differ in {shown}{more}; give each recipe "
                "its own experiment_name (or report them from separate folders)"
            )


def collect(sweep_dir: str | Path) -> dict[str, list[dict[str, Any]]]:
    """row name -> the metrics.json contents of its seeds (with ``seed``, ``folder`` and, for a trained job, its
    :func:`recipe` added). A trained job is a folder with ``metrics.json`` and ``config.yaml``; a scored baseline
    (``beacon.eval baseline=NAME out=...``) a folder whose ``metrics.json`` names the baseline in its provenance
    (row: the baseline's name)."""
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    sweep_dir = Path(sweep_dir)
    for metrics_file in sorted(sweep_dir.rglob("metrics.json")):
        metrics = json.loads(metrics_file.read_text())
        config_file = metrics_file.parent / "config.yaml"
        baseline = metrics.get("provenance", {}).get("baseline")
        if config_file.is_file():
            config = yaml.safe_load(config_file.read_text())
            ablation = config.get("ablation_name", "none")
            row, seed = (config["experiment_name"] if ablation == "none" else ablation), config.get("seed")
            metrics["schedule"] = schedule(config)
            metrics["recipe"] = recipe(config)
        elif baseline:
            row, seed = baseline, metrics["provenance"].get("baseline_seed", 0)
        else:
            continue
        folder = metrics_file.parent.relative_to(sweep_dir).as_posix()
        rows[row].append({**metrics, "seed": seed, "folder": folder})
    return dict(rows)


def schedule(config: dict[str, Any]) -> str:
    """A job's training schedule in words, e.g. ``stage1 150 × 16, stage2 150 × 8`` (optimiser steps × batch)."""
    optim = config.get("optim", {})
    return ", ".join(
        f"{stage} {optim[stage]['max_steps']} × {optim[stage]['batch_size']}"
        for stage in config.get("stages", [])
        if stage in optim
    )


#: The grounding diagnostics: name -> (where in metrics.json, where its sample count is — a percentage of those
#: samples — or None for a metric that is not one, its bounds).
DIAGNOSTICS: dict[str, tuple[tuple[str, ...], tuple[str, ...] | None, tuple[float, float]]] = {
    "follows_swap": (("swap", "follows_swap"), ("swap", "count"), (0.0, 100.0)),
    "moved": (("swap", "moved"), ("swap", "count"), (0.0, 100.0)),
    "swapped_geo_acc_mean": (("swap", "swapped", "geo_acc_mean"), ("swap", "count"), (0.0, 100.0)),
    "corrupted_drop": (("corrupted", "drop"), None, (-100.0, 100.0)),
    "referent_located": (("referent", "located"), ("referent", "count"), (0.0, 100.0)),
    **{
        f"{family}_geo_acc_mean": (("by_family", family, "geo_acc_mean"), ("by_family", family, "count"), (0.0, 100.0))
        for family in ("landmark", "ego", "layout")
    },
    **{
        f"chance_{level}": (("chance", level, "geo_acc_mean"), None, (0.0, 100.0))
        for level in ("random_object", "random_traversable", "straight_ahead")
    },
}


#: Per-group blocks of every metrics.json kept in the results (the groups every seed has), with these metrics,
#: and the title of each one's table in results.md.
BREAKDOWNS = {
    "by_family": "GeoAcc by instruction family (val)",
    "by_occlusion_cause": "GeoAcc by occlusion cause (val_occluded: what hides the target)",
}
BREAKDOWN_KEYS = ("geo_acc_mean", "euc_acc_mean", "sir")


def _lookup(job: dict[str, Any], path: tuple[str, ...]) -> float | None:
    value: Any = job
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return float(value)


def _block(blocks: list[dict[str, Any]], keys: list[str] | tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """One metrics block (val, a family, …) over seeds: each key a :func:`beacon.intervals.proportion` of the
    block's ``count`` samples, and ``count`` itself (mean, no interval)."""
    counts = [block["count"] for block in blocks]
    out = {key: intervals.proportion([block[key] for block in blocks], counts) for key in keys}
    out["count"] = {"mean": float(np.mean(counts)), "ci95": None, "seeds": len(blocks), "values": counts}
    return out


def aggregate(jobs: list[dict[str, Any]]) -> dict[str, Any]:
    """subset -> metric -> {mean, ci95, seeds, values, and var for a proportion} (docs/metrics.md, "Intervals and
    verdicts"); ``diagnostics`` holds the grounding diagnostics (counterfactual swap, corrupted reference,
    per-family GeoAcc, chance levels) that every seed reports; ``baseline`` the scored baseline's name (None for
    a trained row)."""
    out: dict[str, Any] = {
        subset: _block([job[subset] for job in jobs], [k for k in jobs[0][subset] if k != "count"])
        for subset in SUBSETS
    }
    diagnostics = {}
    for name, (path, count_path, bounds) in DIAGNOSTICS.items():
        values = [_lookup(job, path) for job in jobs]
        if any(v is None for v in values):
            continue
        if count_path is None:
            diagnostics[name] = intervals.bounded_mean(values, bounds)
        else:
            diagnostics[name] = intervals.proportion(values, [_lookup(job, count_path) for job in jobs])
    out["diagnostics"] = diagnostics
    out["schedules"] = sorted({job["schedule"] for job in jobs if job.get("schedule")})
    out["datasets"] = sorted(
        {job["provenance"]["data_manifest_hash"] for job in jobs if job.get("provenance", {}).get("data_manifest_hash")}
    )
    out["baseline"] = jobs[0].get("provenance", {}).get("baseline")
    for breakdown in BREAKDOWNS:
        groups = set.intersection(*(set(job.get(breakdown, {})) for job in jobs))
        out[breakdown] = {
            group: _block([job[breakdown][group] for job in jobs], BREAKDOWN_KEYS) for group in sorted(groups)
        }
    return out


def _cell(entry: dict[str, Any] | None, paper: float | None) -> str:
    """``mean [low, high] (paper)``; — for a missing entry, no interval where there is none."""
    text = "—" if entry is None else f"{entry['mean']:.2f}"
    if entry is not None and entry["ci95"] is not None:
        text += f" [{entry['ci95'][0]:.2f}, {entry['ci95'][1]:.2f}]"
    return text + (f" ({paper:.2f})" if paper is not None else "")


def markdown(results: dict[str, Any]) -> str:
    lines = [
        "# Results",
        "",
        "Mean over seeds [95% interval: Wilson's at the seeds' spread for a percentage of samples, Student's t over "
        "seeds clipped to the metric's bounds otherwise; docs/metrics.md, \"Intervals and verdicts\"]; the paper's "
        "number in parentheses.",
        "",
    ]
    schedules = sorted({s for result in results.values() for s in result.get("schedules", [])})
    if schedules:
        lines += ["Training schedules (optimiser steps × batch): " + "; ".join(schedules) + ".", ""]
    mixed = {row: result["datasets"] for row, result in results.items() if len(result.get("datasets", [])) > 1}
    if mixed:
        named = "; ".join(f"{row} ({', '.join(datasets)})" for row, datasets in mixed.items())
        lines += [f"Rows whose seeds were evaluated on different datasets (data fingerprints): {named}.", ""]
    tabled = {row for rows in TABLES.values() for row in rows}
    others = tuple(row for row in results if row not in tabled)
    for title, rows in {**TABLES, **({"Other rows": others} if others else {})}.items():
        present = [r for r in rows if r in results or r in findings.PAPER]
        lines += [
            f"## {title}",
            "",
            "| row | seeds | " + " | ".join(f"{s} {findings.LABELS[c]}" for s in SUBSETS for c in COLUMNS) + " |",
        ]
        lines.append("|---|---:|" + "---:|" * len(SUBSETS) * len(COLUMNS))
        for row in present:
            ours = results.get(row, {})
            seeds = ours.get("val", {}).get("geo_acc_mean", {}).get("seeds", 0)
            cells = [
                _cell(ours.get(s, {}).get(c), findings.PAPER.get(row, {}).get(s, {}).get(c))
                for s in SUBSETS
                for c in COLUMNS
            ]
            lines.append(f"| {row} | {seeds} | " + " | ".join(cells) + " |")
        lines.append("")
    diagnosed = [row for row in results if results[row].get("diagnostics")]
    if diagnosed:
        names = [name for name in DIAGNOSTICS if any(name in results[row]["diagnostics"] for row in diagnosed)]
        lines += [
            "## Does it read the instruction?",
            "",
            "Counterfactual swap (landmark samples asked about another object), corrupted reference (the referring "
            "words replaced by an absent colour and category: the drop in GeoAcc), GeoAcc per instruction family, "
            "and the split's chance levels (a random object with the right relation — compare with landmark —, a "
            "random traversable cell, straight ahead); for a fusion that locates referents, how often it finds the "
            "named object (referent_located, within 1 m); definitions in docs/metrics.md.",
            "",
            "| row | " + " | ".join(names) + " |",
            "|---|" + "---:|" * len(names),
        ]
        for row in diagnosed:
            cells = [_cell(results[row]["diagnostics"].get(name), None) for name in names]
            lines.append(f"| {row} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += _breakdown_tables(results)
    lines += findings.markdown(results)
    return "\n".join(lines)


def _breakdown_tables(results: dict[str, Any]) -> list[str]:
    """One table per breakdown: a row per result row, a column per group (GeoAcc mean [95% interval], and n)."""
    lines = []
    for breakdown, title in BREAKDOWNS.items():
        rows = [row for row in results if results[row].get(breakdown)]
        groups = sorted({group for row in rows for group in results[row][breakdown]})
        if not groups:
            continue
        lines += [f"## {title}", "", "| row | " + " | ".join(groups) + " |", "|---|" + "---:|" * len(groups)]
        for row in rows:
            cells = []
            for group in groups:
                block = results[row][breakdown].get(group)
                cells.append(
                    "—" if block is None else f"{_cell(block['geo_acc_mean'], None)} (n={block['count']['mean']:.0f})"
                )
            lines.append(f"| {row} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def latex(results: dict[str, Any]) -> str:
    lines = []
    for title, rows in TABLES.items():
        lines += [
            f"% {title}",
            "\\begin{tabular}{l" + "r" * len(SUBSETS) * len(COLUMNS) + "}",
            "\\toprule",
            "Row & "
            + " & ".join(f"{s.replace('_', ' ')} {findings.LABELS[c]}" for s in SUBSETS for c in COLUMNS)
            + " \\\\",
            "\\midrule",
        ]
        for row in rows:
            if row not in results:
                continue
            cells = [_cell(results[row][s].get(c), None) for s in SUBSETS for c in COLUMNS]
            lines.append(row.replace("_", "\\_") + " & " + " & ".join(cells) + " \\\\")
        lines += ["\\bottomrule", "\\end{tabular}", ""]
    return "\n".join(lines)


def report(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Any]:
    """Aggregate a sweep and write results.{md,csv,tex,json}; returns the results keyed by row."""
    jobs = collect(sweep_dir)
    if not jobs:
        raise SystemExit(f"no finished jobs (metrics.json + config.yaml) under {sweep_dir}")
    check_rows(jobs)
    results = {row: aggregate(seeds) for row, seeds in sorted(jobs.items())}
    for row in results:
        results[row]["paper"] = findings.PAPER.get(row)
    out = Path(out_dir or sweep_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    (out / "results.md").write_text(markdown(results))
    (out / "results.tex").write_text(latex(results))
    with open(out / "results.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["row", "subset", "metric", "mean", "ci95_low", "ci95_high", "seeds", "paper"])
        for row, result in results.items():
            for subset in (*SUBSETS, "diagnostics"):
                for metric, entry in result[subset].items():
                    low, high = entry["ci95"] if entry["ci95"] else ("", "")
                    paper = (findings.PAPER.get(row) or {}).get(subset, {}).get(metric, "")
                    writer.writerow([row, subset, metric, entry["mean"], low, high, entry["seeds"], paper])
    return results


@command("report")
def main(cfg: DictConfig) -> None:
    if not cfg.dir:
        raise SystemExit("usage: python -m beacon.report dir=SWEEP_DIR [out=DIR]")
    print(markdown(report(cfg.dir, output_dir(cfg.out, cfg.dir))))


if __name__ == "__main__":
    main()

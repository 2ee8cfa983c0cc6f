"""``python -m beacon.report dir=SWEEP_DIR [out=DIR]``: a sweep's jobs as the paper's Tables I–III.

Every job folder under ``dir`` with a ``metrics.json`` and a ``config.yaml`` is one (row, seed); the row is the
ablation name, or the experiment name for ``ablation_name: none``. Each metric is the mean over seeds with a 95%
confidence interval from Student's t (none with a single seed), and the paper's number beside it where the paper
reports one. Writes ``results.md``, ``results.csv``, ``results.tex`` and ``results.json`` (keyed by row name) into
``out``, else ``hydra.run.dir`` when given, else ``dir``. A Hydra app (conf/report.yaml, :func:`beacon.config.command`).
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from omegaconf import DictConfig
from scipy import stats

from beacon import findings
from beacon.cli import output_dir
from beacon.config import command

SUBSETS = ("val", "val_occluded")
COLUMNS = ("geo_acc_mean", "euc_acc_mean", "sir", "geo_acc_snap_mean")

#: The paper's numbers (percent): row -> subset -> metric.
PAPER: dict[str, dict[str, dict[str, float]]] = {
    "full": {
        "val": {"geo_acc_mean": 57.72, "euc_acc_mean": 60.17, "sir": 2.13, "geo_acc_snap_mean": 58.50},
        "val_occluded": {"geo_acc_mean": 42.83, "euc_acc_mean": 45.36, "sir": 2.60, "geo_acc_snap_mean": 43.56},
    },
    "vlm_point_head": {
        "val": {"geo_acc_mean": 41.25, "euc_acc_mean": 50.15, "sir": 19.81, "geo_acc_snap_mean": 47.50},
        "val_occluded": {"geo_acc_mean": 32.15, "euc_acc_mean": 39.17, "sir": 20.00, "geo_acc_snap_mean": 36.99},
    },
    "no_stage1_no_3dpe": {
        "val": {"geo_acc_mean": 54.76},
        "val_occluded": {"geo_acc_mean": 40.06, "euc_acc_mean": 42.49, "sir": 2.37},
    },
    "no_3dpe": {
        "val": {"geo_acc_mean": 54.36},
        "val_occluded": {"geo_acc_mean": 40.22, "euc_acc_mean": 42.64, "sir": 2.62},
    },
    "no_stage1": {
        "val": {"geo_acc_mean": 53.59},
        "val_occluded": {"geo_acc_mean": 37.93, "euc_acc_mean": 40.31, "sir": 2.50},
    },
    "no_bev": {
        "val": {"geo_acc_mean": 48.40},
        "val_occluded": {"geo_acc_mean": 37.26, "euc_acc_mean": 43.82, "sir": 16.53},
    },
    "no_bev_output": {
        "val": {"geo_acc_mean": 48.57},
        "val_occluded": {"geo_acc_mean": 37.45, "euc_acc_mean": 43.84, "sir": 15.73},
    },
    "no_bev_encoder": {
        "val": {"geo_acc_mean": 52.80},
        "val_occluded": {"geo_acc_mean": 36.97, "euc_acc_mean": 42.01, "sir": 11.08},
    },
    "img_only": {"val": {"geo_acc_mean": 55.99, "sir": 3.22}, "val_occluded": {"geo_acc_mean": 41.52, "sir": 3.77}},
    "geom_only": {"val": {"geo_acc_mean": 51.67, "sir": 9.54}, "val_occluded": {"geo_acc_mean": 36.93, "sir": 12.51}},
    "no_gate": {"val": {"geo_acc_mean": 56.96, "sir": 2.12}, "val_occluded": {"geo_acc_mean": 42.34, "sir": 2.62}},
}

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


def collect(sweep_dir: str | Path) -> dict[str, list[dict[str, Any]]]:
    """row name -> the metrics.json contents of its seeds (with ``seed`` added). A trained job is a folder with
    ``metrics.json`` and ``config.yaml``; a scored baseline (``beacon.eval baseline=NAME out=...``) a folder whose
    ``metrics.json`` names the baseline in its provenance (row: the baseline's name)."""
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for metrics_file in sorted(Path(sweep_dir).rglob("metrics.json")):
        metrics = json.loads(metrics_file.read_text())
        config_file = metrics_file.parent / "config.yaml"
        baseline = metrics.get("provenance", {}).get("baseline")
        if config_file.is_file():
            config = yaml.safe_load(config_file.read_text())
            ablation = config.get("ablation_name", "none")
            row, seed = (config["experiment_name"] if ablation == "none" else ablation), config.get("seed")
            metrics["schedule"] = schedule(config)
        elif baseline:
            row, seed = baseline, metrics["provenance"].get("baseline_seed", 0)
        else:
            continue
        rows[row].append({**metrics, "seed": seed})
    return dict(rows)


def schedule(config: dict[str, Any]) -> str:
    """A job's training schedule in words, e.g. ``stage1 150 × 16, stage2 150 × 8`` (optimiser steps × batch)."""
    optim = config.get("optim", {})
    return ", ".join(
        f"{stage} {optim[stage]['max_steps']} × {optim[stage]['batch_size']}"
        for stage in config.get("stages", [])
        if stage in optim
    )


def _spread(values: list[float]) -> dict[str, Any]:
    """{mean, ci95 (t-based 95% interval over seeds, None for one seed), seeds, values (one per seed)}."""
    array = np.array(values, dtype=np.float64)
    mean = float(array.mean())
    ci = None
    if len(array) > 1:
        half = float(stats.t.ppf(0.975, len(array) - 1) * array.std(ddof=1) / math.sqrt(len(array)))
        ci = [mean - half, mean + half]
    return {"mean": mean, "ci95": ci, "seeds": len(array), "values": array.tolist()}


DIAGNOSTICS = {
    "follows_swap": ("swap", "follows_swap"),
    "moved": ("swap", "moved"),
    "swapped_geo_acc_mean": ("swap", "swapped", "geo_acc_mean"),
    "corrupted_drop": ("corrupted", "drop"),
    "referent_located": ("referent", "located"),
    "landmark_geo_acc_mean": ("by_family", "landmark", "geo_acc_mean"),
    "ego_geo_acc_mean": ("by_family", "ego", "geo_acc_mean"),
    "layout_geo_acc_mean": ("by_family", "layout", "geo_acc_mean"),
    "chance_random_object": ("chance", "random_object", "geo_acc_mean"),
    "chance_random_traversable": ("chance", "random_traversable", "geo_acc_mean"),
    "chance_straight_ahead": ("chance", "straight_ahead", "geo_acc_mean"),
}


#: Per-group blocks of every metrics.json kept in the results (the groups every seed has), with these metrics,
#: and the title of each one's table in results.md.
BREAKDOWNS = {
    "by_family": "GeoAcc by instruction family (val)",
    "by_occlusion_cause": "GeoAcc by occlusion cause (val_occluded: what hides the target)",
}
BREAKDOWN_KEYS = ("geo_acc_mean", "euc_acc_mean", "sir", "count")


def _lookup(job: dict[str, Any], path: tuple[str, ...]) -> float | None:
    value: Any = job
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return float(value)


def aggregate(jobs: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """subset -> metric -> {mean, ci95 (or None), seeds}; ``diagnostics`` holds the grounding diagnostics
    (counterfactual swap, corrupted reference, per-family GeoAcc, chance levels) that every seed reports."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for subset in SUBSETS:
        keys = [k for k in jobs[0][subset] if k != "count"]
        out[subset] = {key: _spread([job[subset][key] for job in jobs]) for key in keys}
        out[subset]["count"] = {
            "mean": float(np.mean([job[subset]["count"] for job in jobs])),
            "ci95": None,
            "seeds": len(jobs),
            "values": [job[subset]["count"] for job in jobs],
        }
    diagnostics = {}
    for name, path in DIAGNOSTICS.items():
        values = [_lookup(job, path) for job in jobs]
        if all(v is not None for v in values):
            diagnostics[name] = _spread(values)
    out["diagnostics"] = diagnostics
    out["schedules"] = sorted({job["schedule"] for job in jobs if job.get("schedule")})
    for breakdown in BREAKDOWNS:
        groups = set.intersection(*(set(job.get(breakdown, {})) for job in jobs))
        out[breakdown] = {
            group: {key: _spread([job[breakdown][group][key] for job in jobs]) for key in BREAKDOWN_KEYS}
            for group in sorted(groups)
        }
    return out


def _cell(entry: dict[str, Any] | None, paper: float | None) -> str:
    text = "—" if entry is None else f"{entry['mean']:.2f}"
    if entry is None:
        return text + (f" ({paper:.2f})" if paper is not None else "")
    if entry["ci95"] is not None:
        text += f" ± {(entry['ci95'][1] - entry['ci95'][0]) / 2:.2f}"
    return text + (f" ({paper:.2f})" if paper is not None else "")


def markdown(results: dict[str, Any]) -> str:
    lines = ["# Results", "", "Mean ± 95% CI half-width over seeds; the paper's number in parentheses.", ""]
    schedules = sorted({s for result in results.values() for s in result.get("schedules", [])})
    if schedules:
        lines += ["Training schedules (optimiser steps × batch): " + "; ".join(schedules) + ".", ""]
    tabled = {row for rows in TABLES.values() for row in rows}
    others = tuple(row for row in results if row not in tabled)
    for title, rows in {**TABLES, **({"Other rows": others} if others else {})}.items():
        present = [r for r in rows if r in results or r in PAPER]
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
                _cell(ours.get(s, {}).get(c), PAPER.get(row, {}).get(s, {}).get(c)) for s in SUBSETS for c in COLUMNS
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
    """One table per breakdown: a row per result row, a column per group (GeoAcc mean ± CI, and n)."""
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
            cells = [_cell(results[row][s].get(c), None).replace("±", "$\\pm$") for s in SUBSETS for c in COLUMNS]
            lines.append(row.replace("_", "\\_") + " & " + " & ".join(cells) + " \\\\")
        lines += ["\\bottomrule", "\\end{tabular}", ""]
    return "\n".join(lines)


def report(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Any]:
    """Aggregate a sweep and write results.{md,csv,tex,json}; returns the results keyed by row."""
    jobs = collect(sweep_dir)
    if not jobs:
        raise SystemExit(f"no finished jobs (metrics.json + config.yaml) under {sweep_dir}")
    results = {row: aggregate(seeds) for row, seeds in sorted(jobs.items())}
    for row in results:
        results[row]["paper"] = PAPER.get(row)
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
                    paper = (PAPER.get(row) or {}).get(subset, {}).get(metric, "")
                    writer.writerow([row, subset, metric, entry["mean"], low, high, entry["seeds"], paper])
    return results


@command("report")
def main(cfg: DictConfig) -> None:
    if not cfg.dir:
        raise SystemExit("usage: python -m beacon.report dir=SWEEP_DIR [out=DIR]")
    print(markdown(report(cfg.dir, output_dir(cfg.out, cfg.dir))))


if __name__ == "__main__":
    main()

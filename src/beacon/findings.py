"""The paper's four findings (Section 5) as checks on a sweep's results (:func:`beacon.report.report`).

Each finding is a list of claims; a claim compares two rows on one metric of one subset. Its effect is the
paper's expected improvement of the first row over the second (higher accuracy, lower SIR), as a difference of
the means over seeds with a Welch t 95% interval (a row with one seed, like a deterministic baseline, counts as
exact). Verdicts: ``holds`` — the interval lies on the paper's side of 0; ``reversed`` — on the other side;
``unresolved`` — it contains 0 (more seeds, or the difference is small). A claim of no difference (the paper's
"3D PE alone does not consistently help") holds while the interval contains 0 — weak evidence when the interval
is wide, which the table shows beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

#: The printed name of each metric key.
LABELS = {"geo_acc_mean": "GeoAcc", "euc_acc_mean": "EucAcc", "sir": "SIR", "geo_acc_snap_mean": "GeoAcc_snap"}

LOWER_IS_BETTER = ("sir",)


@dataclass(frozen=True)
class Claim:
    """``better`` beats ``worse`` on ``subset``/``metric`` (or, with ``no_difference``, the two are level)."""

    better: str
    worse: str
    subset: str
    metric: str
    no_difference: bool = False


def _ablations(subset: str, metric: str, rows: tuple[str, ...]) -> list[Claim]:
    return [Claim("full", row, subset, metric) for row in rows]


_ALL_ABLATIONS = (
    "no_stage1",
    "no_3dpe",
    "no_stage1_no_3dpe",
    "no_bev_encoder",
    "no_bev_output",
    "no_bev",
    "img_only",
    "geom_only",
    "no_gate",
)

FINDINGS: list[tuple[str, list[Claim]]] = [
    (
        "Finding 1: BEACON outperforms the image-space and reference baselines, especially under occlusion",
        [
            Claim("full", "vlm_point_head", "val", "geo_acc_mean"),
            Claim("full", "vlm_point_head", "val_occluded", "geo_acc_mean"),
            Claim("full", "straight_ahead", "val_occluded", "geo_acc_mean"),
            Claim("full", "random_traversable", "val_occluded", "geo_acc_mean"),
            Claim("full", "visible_floor_oracle", "val_occluded", "geo_acc_mean"),
        ],
    ),
    (
        "Finding 2: supervised adaptation alone is insufficient; removing any major component costs accuracy",
        [Claim("full", "vlm_point_head", "val", "geo_acc_mean"), *_ablations("val", "geo_acc_mean", _ALL_ABLATIONS)],
    ),
    (
        "Finding 3: the gains are not just from snapping; the Ego-Aligned VLM helps occluded EucAcc; 3D PE alone "
        "does not consistently help",
        [
            Claim("full", "vlm_point_head", "val", "euc_acc_mean"),
            Claim("full", "vlm_point_head", "val", "geo_acc_snap_mean"),
            Claim("full", "vlm_point_head", "val_occluded", "euc_acc_mean"),
            Claim("full", "vlm_point_head", "val_occluded", "geo_acc_snap_mean"),
            *_ablations("val_occluded", "euc_acc_mean", ("no_stage1_no_3dpe", "no_stage1", "no_3dpe")),
            Claim("no_stage1", "no_stage1_no_3dpe", "val_occluded", "geo_acc_mean", no_difference=True),
        ],
    ),
    (
        "Finding 4: BEACON yields far fewer non-traversable predictions, from its BEV-space modelling",
        [
            Claim("full", "vlm_point_head", "val", "sir"),
            Claim("full", "vlm_point_head", "val_occluded", "sir"),
            *_ablations("val_occluded", "sir", ("no_bev", "no_bev_output", "no_bev_encoder")),
        ],
    ),
]


def difference(better: list[float], worse: list[float], lower_is_better: bool = False) -> dict[str, Any]:
    """The expected improvement of ``better`` over ``worse`` (per-seed values): {effect, ci95 or None}.

    Welch's interval; a side with one value has no variance (an exact, deterministic row); with one value on
    both sides there is no interval.
    """
    a, b = np.asarray(better, dtype=np.float64), np.asarray(worse, dtype=np.float64)
    effect = float(a.mean() - b.mean()) * (-1.0 if lower_is_better else 1.0)
    terms = [x.var(ddof=1) / len(x) if len(x) > 1 else 0.0 for x in (a, b)]
    se2 = sum(terms)
    if len(a) == 1 and len(b) == 1:
        return {"effect": effect, "ci95": None}
    if se2 == 0.0:
        return {"effect": effect, "ci95": [effect, effect]}
    df = se2**2 / sum(t**2 / (len(x) - 1) for t, x in zip(terms, (a, b), strict=True) if len(x) > 1 and t > 0)
    half = float(stats.t.ppf(0.975, df) * math.sqrt(se2))
    return {"effect": effect, "ci95": [effect - half, effect + half]}


def verdict(effect: dict[str, Any], no_difference: bool = False) -> str:
    low, high = effect["ci95"] if effect["ci95"] is not None else (effect["effect"], effect["effect"])
    if no_difference:
        return "holds (no difference detected)" if low <= 0.0 <= high else "does not hold"
    if effect["ci95"] is None:
        return "holds (one seed, no interval)" if effect["effect"] > 0 else "reversed (one seed, no interval)"
    return "holds" if low > 0.0 else "reversed" if high < 0.0 else "unresolved"


def check(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Every finding's claims with their effect and verdict (claims whose rows are missing are left out)."""
    checked = []
    for title, claims in FINDINGS:
        rows = []
        for claim in claims:
            entries = [results.get(r, {}).get(claim.subset, {}).get(claim.metric) for r in (claim.better, claim.worse)]
            if any(entry is None for entry in entries):
                continue
            effect = difference(entries[0]["values"], entries[1]["values"], claim.metric in LOWER_IS_BETTER)
            rows.append({"claim": claim, **effect, "verdict": verdict(effect, claim.no_difference)})
        checked.append({"title": title, "claims": rows})
    return checked


#: What a finding says when none of the rows its claims compare is among the results (e.g. make demo's two rows).
NOT_CHECKED = (
    "Not checked: none of the row pairs its claims compare was run here "
    "(experiments/ablation_table/sweep.sh runs them all)."
)


def markdown(results: dict[str, Any]) -> list[str]:
    """The findings section of results.md."""
    lines = [
        "## The paper's findings on this benchmark",
        "",
        "Effect: the paper's expected improvement of the first row over the second in points (higher accuracy, "
        "lower SIR), mean over seeds with a Welch 95% interval; holds / reversed: the interval excludes 0 on the "
        "paper's / the other side; unresolved: it contains 0.",
        "",
    ]
    for finding in check(results):
        if not finding["claims"]:
            lines += [f"### {finding['title']}", "", NOT_CHECKED, ""]
            continue
        held = sum(row["verdict"].startswith("holds") for row in finding["claims"])
        lines += [f"### {finding['title']}", "", f"{held} of {len(finding['claims'])} claims hold.", ""]
        lines += ["| claim | subset | metric | effect | 95% interval | verdict |", "|---|---|---|---:|---|---|"]
        for row in finding["claims"]:
            claim = row["claim"]
            relation = "level with" if claim.no_difference else "beats"
            interval = "—" if row["ci95"] is None else f"[{row['ci95'][0]:.2f}, {row['ci95'][1]:.2f}]"
            lines.append(
                f"| {claim.better} {relation} {claim.worse} | {claim.subset} | {LABELS[claim.metric]} | "
                f"{row['effect']:+.2f} | {interval} | {row['verdict']} |"
            )
        lines.append("")
    return lines

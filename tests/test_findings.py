"""The findings checks: Welch intervals against scipy's own t-test, verdicts, and the report's use of them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from beacon import findings
from beacon.report import aggregate, collect, markdown

WELCH_CASES = [([10.0, 11.0, 12.0], [1.0, 2.0, 3.0]), ([5.0, 9.0, 4.0, 7.0], [6.0, 6.5]), ([1.0, 2.0], [3.0, 1.0])]


@pytest.mark.parametrize("better, worse", WELCH_CASES)
def test_difference_is_welchs_interval(better, worse) -> None:
    effect = findings.difference(better, worse)
    expected = stats.ttest_ind(better, worse, equal_var=False).confidence_interval(0.95)
    assert effect["effect"] == pytest.approx(np.mean(better) - np.mean(worse))
    assert effect["ci95"] == pytest.approx([expected.low, expected.high])


def test_difference_with_an_exact_row_and_lower_is_better() -> None:
    # one side exact (a deterministic baseline): se² = var(a)/3 = 1/3, df = 2, half-width t(.975, 2)·√(1/3) = 2.484
    effect = findings.difference([1.0, 2.0, 3.0], [0.0])
    assert effect["effect"] == 2.0 and effect["ci95"] == pytest.approx([2 - 2.4841, 2 + 2.4841], abs=1e-3)
    assert findings.verdict(effect) == "unresolved"
    # SIR 2 vs 11 is a +9 improvement; se² = var([10, 12])/2 = 1, df = 1, half-width t(.975, 1) = 12.706
    sir = findings.difference([2.0, 2.0], [10.0, 12.0], lower_is_better=True)
    assert sir["effect"] == 9.0 and sir["ci95"] == pytest.approx([9 - 12.706, 9 + 12.706], abs=1e-3)
    assert findings.verdict(sir) == "unresolved"
    assert findings.verdict(findings.difference([5.0], [7.0])) == "reversed (one seed, no interval)"
    assert findings.verdict({"effect": -3.0, "ci95": [-4.0, -2.0]}) == "reversed"
    assert (
        findings.verdict({"effect": 0.5, "ci95": [-1.0, 2.0]}, no_difference=True) == "holds (no difference detected)"
    )
    assert findings.verdict({"effect": 3.0, "ci95": [2.0, 4.0]}, no_difference=True) == "does not hold"


def _job(geo: float, occluded_geo: float, sir: float) -> dict:
    block = {"geo_acc_mean": geo, "euc_acc_mean": geo, "geo_acc_snap_mean": geo, "sir": sir, "count": 100}
    occluded = {**block, "geo_acc_mean": occluded_geo, "count": 40}
    return {"val": block, "val_occluded": occluded}


def test_check_reads_the_rows_it_needs() -> None:
    results = {
        "full": aggregate([_job(50, 40, 2), _job(52, 41, 3), _job(51, 42, 2)]),
        "vlm_point_head": aggregate([_job(40, 30, 20), _job(41, 31, 19), _job(42, 29, 21)]),
    }
    checked = {f["title"][:9]: f["claims"] for f in findings.check(results)}
    first = checked["Finding 1"]  # only the vlm_point_head claims: the baselines are absent
    assert [(c["claim"].worse, c["claim"].subset) for c in first] == [
        ("vlm_point_head", "val"),
        ("vlm_point_head", "val_occluded"),
    ]
    assert all(c["verdict"] == "holds" for c in first) and first[0]["effect"] == pytest.approx(10.0)
    assert [c["verdict"] for c in checked["Finding 4"]] == ["holds", "holds"]
    text = markdown(results)
    assert "### Finding 2" in text and "| full beats vlm_point_head | val | GeoAcc | +10.00 |" in text
    # make demo's two rows compare nothing the findings name: each says so instead of "0 of 0 claims hold"
    demo = findings.markdown({"full": results["full"], "full_xattn": results["vlm_point_head"]})
    assert demo.count(findings.NOT_CHECKED) == 4 and not any("claims hold" in line for line in demo)


def test_collect_takes_scored_baselines(tmp_path) -> None:
    folder = tmp_path / "random_traversable-s1"
    folder.mkdir()
    metrics = {**_job(5, 4, 30), "provenance": {"baseline": "random_traversable", "baseline_seed": 1}}
    (folder / "metrics.json").write_text(json.dumps(metrics))
    (tmp_path / "stray").mkdir()
    (tmp_path / "stray" / "metrics.json").write_text(json.dumps(_job(1, 1, 1)))  # neither a job nor a baseline
    rows = collect(tmp_path)
    assert list(rows) == ["random_traversable"] and rows["random_traversable"][0]["seed"] == 1

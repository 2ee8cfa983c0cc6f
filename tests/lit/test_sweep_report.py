"""A two-row sweep: job folders named from the choices, finished jobs skipped on re-run, the report, and a sweep
stopped mid-way and restarted giving the same table."""

from __future__ import annotations

import csv
import json
import shutil

import pytest
import torch

from tests.lit.conftest import beacon, shared_data_dir

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes


def _state(checkpoint) -> dict[str, torch.Tensor]:
    return torch.load(checkpoint, weights_only=True, map_location="cpu")["state_dict"]


def test_sweep_resume_and_report(tmp_path) -> None:
    sweep = tmp_path / "sweep"
    command = [
        "-m",
        "experiment=smoke",
        "+ablation=none,no_gate",
        f"paths.data_dir={shared_data_dir()}",
        f"hydra.sweep.dir={sweep}",
    ]
    first = beacon("train", *command).stdout
    assert {p.name for p in sweep.iterdir() if p.is_dir()} == {"smoke-none-s0", "smoke-no_gate-s0"}
    # the two rows differ in Stage 2 only: the second job reuses the first's Stage 1 (beacon.lit.stage1_reuse)
    assert first.count("stage1: reusing the finished Stage 1 of") == 1 and "steps reused from" in first
    stage1 = {job: sweep / job / "stage1" for job in ("smoke-none-s0", "smoke-no_gate-s0")}
    recipes = [json.loads((folder / "recipe.json").read_text()) for folder in stage1.values()]
    assert recipes[0] == recipes[1]
    weights = [_state(folder / "checkpoints" / "last.ckpt") for folder in stage1.values()]
    assert weights[0].keys() == weights[1].keys() and all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    # Those are the weights the job would have trained itself: one recipe trains to bitwise-equal weights
    # (tests/reliability/test_same_seed.py), and restoring a finished Stage 1 gives the uninterrupted Stage 2
    # (below, and tests/reliability/test_kill_and_resume.py).
    assert beacon("train", *command).stdout.count("skipping") == 2
    beacon("report", f"dir={sweep}")
    results = json.loads((sweep / "results.json").read_text())
    assert set(results) == {"smoke", "no_gate"}
    mine = json.loads((sweep / "smoke-no_gate-s0" / "metrics.json").read_text())
    entry = results["no_gate"]["val"]["geo_acc_mean"]
    assert entry["mean"] == pytest.approx(mine["val"]["geo_acc_mean"]) and entry["seeds"] == 1

    # A sweep stopped while one job was in its Stage 2 (Stage 1's checkpoint there, no Stage 2, no metrics.json):
    # the same command with ckpt_path=last skips the finished job, restores the other's Stage 1, trains its Stage 2,
    # and the report is the same table.
    (sweep / "smoke-no_gate-s0" / "metrics.json").unlink()
    shutil.rmtree(sweep / "smoke-no_gate-s0" / "stage2")
    rerun = beacon("train", *command, "ckpt_path=last").stdout
    assert rerun.count("skipping") == 1
    beacon("report", f"dir={sweep}")
    assert json.loads((sweep / "results.json").read_text()) == results
    assert 0.0 <= entry["ci95"][0] <= entry["mean"] <= entry["ci95"][1] <= 100.0  # one seed: Wilson's at its count
    assert results["no_gate"]["paper"]["val"]["geo_acc_mean"] == 56.96
    markdown = (sweep / "results.md").read_text()
    assert "Table III" in markdown and "(56.96)" in markdown and "Other rows" in markdown
    # the grounding diagnostics travel from each job's metrics.json into the report
    assert results["no_gate"]["diagnostics"]["follows_swap"]["mean"] == pytest.approx(mine["swap"]["follows_swap"])
    assert "Does it read the instruction?" in markdown
    rows = list(csv.DictReader((sweep / "results.csv").read_text().splitlines()))
    assert {r["row"] for r in rows} == {"smoke", "no_gate"} and (sweep / "results.tex").is_file()
    assert any(r["subset"] == "diagnostics" and r["metric"] == "follows_swap" for r in rows)


def test_confidence_interval_over_seeds() -> None:
    from beacon.report import aggregate

    jobs = [{s: {"geo_acc_mean": v, "count": 10} for s in ("val", "val_occluded")} for v in (40.0, 44.0, 48.0)]
    entry = aggregate(jobs)["val"]["geo_acc_mean"]
    # p = 0.44 over 3 × 10 samples: the sampling variance 0.44 · 0.56 / 30 = 0.00821 beats the seed spread
    # 0.04² / 3 = 0.00053, so n = 30; Wilson(0.44, 30): centre 0.50403 / 1.12805 = 0.44681, half-width
    # 1.95996 / 1.12805 · √(0.2464 / 30 + 3.8415 / 3600) = 0.16738 → [0.2794, 0.6142]
    assert entry["mean"] == pytest.approx(44.0) and entry["ci95"] == pytest.approx([27.94, 61.42], abs=5e-3)

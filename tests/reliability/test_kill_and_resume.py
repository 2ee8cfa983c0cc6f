"""A real training process killed with SIGKILL in Stage 1 and again in Stage 2, mid-epoch, resumes with
``ckpt_path=last`` and ends with exactly the metrics of an uninterrupted run (same seed, deterministic mode)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from tests.lit.conftest import beacon, shared_data_dir
from tests.processes import start, wait_on_progress

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes


def _options() -> list[str]:
    return [
        "experiment=smoke",
        f"paths.data_dir={shared_data_dir()}",
        "trainer.deterministic=true",
        "trainer.max_epochs=-1",
        "optim.stage1.max_steps=24",  # 3 epochs of the 8-batch smoke split: kills land mid-epoch, resumes cross epochs
        "optim.stage2.max_steps=12",
        "checkpoint.every_n_steps=5",
        "stage1_reuse=false",  # the killed run trains its own Stage 1, not the reference's beside it
    ]


def _kill_after_first_checkpoint(command: list[str], run: Path, stage: str, log: Path) -> int:
    """Start the run, SIGKILL it as soon as ``run/<stage>/checkpoints/last.ckpt`` exists; return the global step
    that checkpoint holds. Waits on the run's progress: its log, its folder."""
    checkpoint = run / stage / "checkpoints" / "last.ckpt"
    process = start(command, log, log)
    wait_on_progress(process, log, [run], until=checkpoint)
    process.kill()
    process.wait()
    return int(torch.load(checkpoint, weights_only=True, map_location="cpu")["global_step"])


def test_sigkill_in_both_stages_then_resume_gives_the_uninterrupted_metrics(tmp_path) -> None:
    options = _options()
    beacon("train", *options, f"hydra.run.dir={tmp_path / 'reference'}")
    reference = json.loads((tmp_path / "reference" / "metrics.json").read_text())

    run = tmp_path / "killed"
    command = [sys.executable, "-m", "beacon.train", *options, f"hydra.run.dir={run}", "ckpt_path=last"]
    log = tmp_path / "killed.log"
    stage1_step = _kill_after_first_checkpoint(command, run, "stage1", log)
    assert 0 < stage1_step < 24 and stage1_step % 8 != 0, f"stage 1 killed at step {stage1_step}: not mid-epoch"
    stage2_step = _kill_after_first_checkpoint(command, run, "stage2", log)
    assert 0 < stage2_step < 12
    assert not (run / "metrics.json").exists()
    resumed = beacon("train", *options, f"hydra.run.dir={run}", "ckpt_path=last")
    assert "stage2: resuming" in resumed.stdout

    metrics = json.loads((run / "metrics.json").read_text())
    for block in ("val", "val_occluded", "by_family", "by_relation"):
        assert metrics[block] == reference[block], block
    stage2 = torch.load(run / "stage2" / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    expected = torch.load(tmp_path / "reference" / "stage2" / "checkpoints" / "last.ckpt", weights_only=True)
    assert stage2["global_step"] == expected["global_step"] == 12
    for name, tensor in expected["state_dict"].items():
        assert torch.equal(stage2["state_dict"][name], tensor), name

"""`trainer=ddp` on two CPU processes (gloo): both stages train on two ranks, the evaluation is gathered from both,
and its metrics equal a single-process evaluation of the same checkpoint; local sweeps with DDP are refused."""

from __future__ import annotations

import json
import sys

import pytest

from tests import processes
from tests.lit.conftest import beacon, smoke

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes


def test_ddp_smoke_metrics_equal_single_process(tmp_path) -> None:
    run_dir = tmp_path / "run"
    # 11 val samples: the ranks' shards are uneven (6 and 5), so a padded or lost sample would change the count.
    out = smoke(tmp_path, "trainer=ddp", "data.val_size=11", own_data=True)
    assert out.stdout.count("on 2 device(s)") == 2, out.stdout[-2000:]
    ddp = json.loads((run_dir / "metrics.json").read_text())
    assert ddp["val"]["count"] == 11
    predictions = (run_dir / "eval" / "predictions.jsonl").read_text().splitlines()
    assert len({json.loads(line)["sample_id"] for line in predictions}) == 11
    single = tmp_path / "single"
    checkpoint = run_dir / "stage2" / "checkpoints" / "last.ckpt"
    beacon("eval", f"ckpt={checkpoint}", f"out={single}", f"data.root={tmp_path / 'data' / 'smoke'}")
    one = json.loads((single / "metrics.json").read_text())
    assert one["val"] == ddp["val"] and one["val_occluded"] == ddp["val_occluded"]
    assert one["by_family"] == ddp["by_family"]


def test_ddp_in_a_local_sweep_is_refused(tmp_path) -> None:
    result = processes.run(
        [
            sys.executable,
            "-m",
            "beacon.train",
            "-m",
            "experiment=smoke",
            "trainer=ddp",
            f"paths.data_dir={tmp_path / 'data'}",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
        ],
    )
    assert result.returncode != 0 and "hydra/launcher=slurm" in result.stderr
    assert not (tmp_path / "data").exists(), "refused before any work"

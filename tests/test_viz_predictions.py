"""beacon.viz.predictions: which samples it draws (by hand), and the command writing pictures and an index."""

from __future__ import annotations

import sys

import numpy as np
import torch

from beacon.viz.predictions import choose
from tests import processes
from tests.smoke_model import untrained_stage2


def test_choose_takes_best_median_and_worst_thirds() -> None:
    errors = np.array([5.0, 0.1, 3.0, 0.2, 9.0, 1.0, 2.0, 7.0, 0.5])  # sorted: 1 3 8 5 6 2 0 7 4
    assert choose(errors, 6) == [("best", 1), ("best", 3), ("median", 5), ("median", 6), ("worst", 4), ("worst", 7)]
    assert len(choose(errors, 30)) == 9, "never the same sample twice"


def test_command_writes_pictures_and_an_index(tiny_dataset, tmp_path) -> None:
    module = untrained_stage2()
    checkpoint = tmp_path / "m.ckpt"
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, checkpoint)
    out = tmp_path / "pictures"
    result = processes.run(
        [
            sys.executable,
            "-m",
            "beacon.viz.predictions",
            f"ckpt={checkpoint}",
            "n=6",
            "limit=12",
            f"data.root={tiny_dataset}",
            f"out={out}",
        ],
    )
    assert result.returncode == 0, result.stderr[-2000:]
    pictures = sorted(p.name for p in out.glob("*.png"))
    assert pictures == ["00_best.png", "01_best.png", "02_median.png", "03_median.png", "04_worst.png", "05_worst.png"]
    index = (out / "index.md").read_text()
    assert index.count("](0") == 6 and "| occluded |" in index

"""The same seed on the same data gives the same run, in the default mode (``trainer.deterministic=false``) on the
CPU: two trainings of both stages end with bitwise-equal weights and equal metrics, and another seed does not. This
is what docs/reliability.md's account of the spread between runs rests on (the spread is the data's order, not the
kernels)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from tests.lit.conftest import smoke

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes

OPTIONS = ("optim.stage1.max_steps=6", "optim.stage2.max_steps=6")


def _weights(run: Path) -> dict[str, torch.Tensor]:
    state = torch.load(run / "stage2" / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    return state["state_dict"]


def test_two_runs_of_one_seed_are_identical_and_another_seed_is_not(tmp_path) -> None:
    runs = {}
    for name, seed in (("a", 0), ("b", 0), ("other", 1)):
        smoke(tmp_path, *OPTIONS, f"seed={seed}", f"hydra.run.dir={tmp_path / name}")
        runs[name] = (json.loads((tmp_path / name / "metrics.json").read_text()), _weights(tmp_path / name))
    (metrics_a, weights_a), (metrics_b, weights_b), (_, weights_other) = runs["a"], runs["b"], runs["other"]
    assert "deterministic: false" in (tmp_path / "a" / "config.yaml").read_text()
    for block in ("val", "val_occluded", "by_family", "by_relation"):
        assert metrics_a[block] == metrics_b[block], block
    assert weights_a.keys() == weights_b.keys()
    assert [k for k in weights_a if not torch.equal(weights_a[k], weights_b[k])] == []
    assert any(not torch.equal(weights_a[k], weights_other[k]) for k in weights_a)

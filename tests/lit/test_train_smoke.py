"""End to end: `python -m beacon.train experiment=smoke` trains both stages, evaluates, and writes the run folder;
a re-run of the finished job is skipped."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from beacon.lit.stages import Stage2Module
from beacon.metrics.evaluation import TABLE_KEYS
from tests.lit.conftest import beacon, shared_data_dir, smoke

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes

# Stage 1 at a large rate for 3 steps moves LoRA B off zero (the export test checks it); Stage 2 at learning rate 0
# leaves the VLM as Stage 1 handed it over, so the hand-over can be checked exactly. The Stage-2 heatmap pictures,
# off in the smoke experiment, are on here (two samples, at the start and the end).
SHARED_RUN = (
    "optim.stage1.max_steps=3",
    "optim.stage1.lr=0.01",
    "optim.stage2.lr=0.0",
    "train_images.every_n_steps=5",
    "train_images.samples=2",
)


@pytest.fixture(scope="module")
def shared_run(tmp_path_factory) -> tuple[Path, str]:
    """One smoke run that the tests of this file read (each changes only a copy): its folder and its stdout."""
    root = tmp_path_factory.mktemp("smoke")
    return root / "run", smoke(root, *SHARED_RUN).stdout


def _copy(shared_run: tuple[Path, str], tmp_path: Path) -> Path:
    run_dir = tmp_path / "run"
    shutil.copytree(shared_run[0], run_dir)
    return run_dir


def test_smoke_run(shared_run, tmp_path) -> None:
    run_dir, out = shared_run
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["val"]["count"] == 12 and 0 < metrics["val_occluded"]["count"] <= 12
    for subset in ("val", "val_occluded"):
        for key in (*TABLE_KEYS, "geo_acc@0.5", "geo_acc@1.0", "geo_acc@1.5", "euc_acc@1.0", "geo_acc_snap@1.5"):
            assert 0.0 <= metrics[subset][key] <= 100.0, key
    assert set(metrics["provenance"]) == {
        "git_commit",
        "config_hash",
        "checkpoint_hash",
        "data_manifest_hash",
        "protocol_version",
    }
    assert sum(block["count"] for block in metrics["by_family"].values()) == 12
    assert set(metrics["by_family"]) <= {"landmark", "ego", "layout"} and metrics["by_relation"]
    predictions = [json.loads(line) for line in (run_dir / "eval" / "predictions.jsonl").read_text().splitlines()]
    assert len(predictions) == 12 and set(predictions[0]) == {"sample_id", "pred_xy", "target_xy", "occluded"}
    assert "geo_acc_mean" in (run_dir / "eval" / "table.md").read_text() and "geo_acc_mean" in out
    assert {p.name for p in (run_dir / "eval" / "viz").glob("*.png")} == {"best.png", "median.png", "worst.png"}
    for stage in ("stage1", "stage2"):
        assert (run_dir / stage / "checkpoints" / "last.ckpt").is_file()
    pictures = {p.name for p in (run_dir / "stage2" / "images").iterdir()}
    assert pictures == {"step_000000.png", "step_000002.png", "final_0.png", "final_1.png"}
    # The checkpoint rebuilds the exact model from the config saved in it, without Hydra.
    checkpoint = torch.load(run_dir / "stage2" / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    module = Stage2Module(**checkpoint["hyper_parameters"])
    module.load_state_dict(checkpoint["state_dict"])
    stage1 = torch.load(run_dir / "stage1" / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    handed_over = {k.removeprefix("vlm."): v for k, v in stage1["state_dict"].items() if k.startswith("vlm.")}
    assert handed_over and all(torch.equal(module.model.vlm.state_dict()[k], v) for k, v in handed_over.items())
    assert "skipping" in smoke(tmp_path, *SHARED_RUN, f"hydra.run.dir={run_dir}").stdout


def test_resume_and_eval_give_the_same_metrics(shared_run, tmp_path) -> None:
    run_dir = _copy(shared_run, tmp_path)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    # Resume: both stages are finished, so each ends at once from its last.ckpt and the evaluation repeats exactly.
    (run_dir / "metrics.json").unlink()
    resumed = smoke(tmp_path, *SHARED_RUN, "ckpt_path=last")
    assert "stage1: resuming" in resumed.stdout and "stage2: resuming" in resumed.stdout
    again = json.loads((run_dir / "metrics.json").read_text())
    assert again["val"] == metrics["val"] and again["val_occluded"] == metrics["val_occluded"]
    # beacon.eval rebuilds the model from the checkpoint's own config and evaluates it on the run's data (not the
    # default data root, and not repeated on the command line); twice, into out= and into hydra.run.dir=, gives
    # identical metrics.
    checkpoint = run_dir / "stage2" / "checkpoints" / "last.ckpt"
    outputs = []
    for k, where in enumerate(("out", "hydra.run.dir")):
        out = tmp_path / f"eval{k}"
        beacon("eval", f"ckpt={checkpoint}", f"{where}={out}")
        outputs.append(json.loads((out / "metrics.json").read_text()))
    assert outputs[0]["val"] == outputs[1]["val"] == metrics["val"]


def test_export_reload_and_merge(shared_run, tmp_path) -> None:
    from beacon.data.datamodule import collate
    from beacon.data.store import open_split
    from beacon.lit.export import export, export_merged, load_export

    run_dir = _copy(shared_run, tmp_path)
    beacon("export", f"ckpt={run_dir / 'stage1/checkpoints/last.ckpt'}")
    from safetensors.torch import load_file

    adapter = load_file(run_dir / "stage1" / "export" / "adapter" / "adapter_model.safetensors")
    lora_b = [v for k, v in adapter.items() if "lora_B" in k]
    assert lora_b and all(v.abs().sum() > 0 for v in lora_b), "LoRA B starts at zero: training must have moved it"

    checkpoint = torch.load(run_dir / "stage2" / "checkpoints" / "last.ckpt", weights_only=True, map_location="cpu")
    module = Stage2Module(**checkpoint["hyper_parameters"])
    module.load_state_dict(checkpoint["state_dict"])
    module.eval()
    batch = collate([open_split(shared_data_dir() / "smoke", "val")[i] for i in range(3)])
    with torch.no_grad():
        expected = module.model(batch).head.logits
        reloaded = load_export(export(module, tmp_path / "small"))
        assert torch.allclose(reloaded.model(batch).head.logits, expected, atol=1e-5)
        small = sum(f.stat().st_size for f in (tmp_path / "small").rglob("*") if f.is_file())
        merged = load_export(export_merged(module, tmp_path / "merged"))
        assert torch.allclose(merged.model(batch).head.logits, expected, atol=1e-4)
    assert not any("lora_" in name for name, _ in merged.named_parameters())
    assert small > 0


def test_max_steps_decide_a_stage_and_an_epoch_limit_that_ends_it_first_warns(tmp_path) -> None:
    # 32 train samples at batch 4: 8 steps an epoch, 12 asked for.
    common = ("stages=[stage2]", "optim.stage2.max_steps=12")
    by_steps = smoke(tmp_path, *common, f"hydra.run.dir={tmp_path / 'steps'}")
    assert "stage2     12 steps" in by_steps.stdout and "stopped at step" not in by_steps.stderr
    by_epochs = smoke(tmp_path, *common, "trainer.max_epochs=1", f"hydra.run.dir={tmp_path / 'epochs'}")
    assert "stage2 stopped at step 8 of optim.stage2.max_steps=12" in by_epochs.stderr

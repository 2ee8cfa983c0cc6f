"""``python -m beacon.pretrain`` at smoke size, as a user runs it: the run folder, the learning curve, the probe,
the exported encoder with its card (loaded by image_branch=timm exactly), the skip of a finished run, and an exact
resume after SIGKILL."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from beacon import zoo
from beacon.models.image_branch.timm import TimmImageBranch
from tests import processes
from tests.lit.conftest import beacon
from tests.reliability.test_kill_and_resume import _kill_after_first_checkpoint

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes

ARCH = "test_resnet.r160_in1k"


def _options(data: Path, steps: int = 6) -> list[str]:
    sizes = {"train_set": (2, 4), "probe.train_set": (1, 2), "probe.test_set": (1, 2)}
    return [
        f"paths.data_dir={data}",
        f"pretrain.encoder.model_name={ARCH}",
        "pretrain.encoder.out_indices=[1,2]",
        "pretrain.encoder.channels=8",
        *(f"pretrain.{name}.scenes={scenes}" for name, (scenes, _) in sizes.items()),
        *(f"pretrain.{name}.poses_per_scene={poses}" for name, (_, poses) in sizes.items()),
        f"pretrain.optim.max_steps={steps}",
        "pretrain.optim.batch_size=4",
        "pretrain.optim.warmup_steps=2",
        "pretrain.curve_every_n_steps=2",
        "pretrain.probe.steps=20",
        "pretrain.loss.category_balance=0.5",
        "checkpoint.every_n_steps=2",
        "trainer.deterministic=true",
        "workers=1",
    ]


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pretrain")
    beacon("pretrain", *_options(root / "data"), f"hydra.run.dir={root / 'run'}")
    return root


def test_the_run_folder_and_metrics(pretrained) -> None:
    run = pretrained / "run"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["steps"] == 6
    assert [p["step"] for p in metrics["learning_curve"]] == [2, 4, 6]
    assert all(0 <= p[f"{t}_acc"] <= 100 for p in metrics["learning_curve"] for t in ("category", "colour"))
    for task in ("category", "colour"):
        for score in ("accuracy", "mean_class_accuracy", "furniture_accuracy"):
            assert 0 <= metrics["probe"][task][score] <= 100
    assert set(metrics["sets"]) == {"train", "probe_train", "probe_test"}
    assert metrics["sets"]["probe_test"]["split"] == "val" and metrics["sets"]["train"]["split"] == "pretrain"
    assert (run / "pretrain" / "checkpoints" / "last.ckpt").is_file() and (run / "config.yaml").is_file()


def test_the_exported_encoder_matches_its_card_and_loads_exactly(pretrained) -> None:
    run = pretrained / "run"
    path = zoo.verified_file("encoder", "model.safetensors", root=run)
    card = json.loads((run / "encoder" / "card.json").read_text())
    assert card["architecture"] == {"model_name": ARCH, "out_indices": "1,2", "channels": "8"}
    assert card["built_by"]["command"].startswith("python -m beacon.pretrain")
    branch = TimmImageBranch(1.6, 0.2, ARCH, weights=str(path), out_indices=(1, 2), encoder_channels=8)
    checkpoint = torch.load(run / "pretrain" / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    for name, tensor in load_file(path).items():
        assert torch.equal(branch.encoder.state_dict()[name], tensor)
        assert torch.equal(checkpoint[f"encoder.{name}"], tensor), name


def test_the_probe_script_reproduces_the_runs_own_probe(pretrained, tmp_path) -> None:
    """experiments/foundation/encoder_probe.py on the exported encoder, with the run's sets, scores what the run
    scored at its end (the same probe on the same frozen features)."""
    script = Path(__file__).resolve().parents[2] / "experiments" / "foundation" / "encoder_probe.py"
    weights = pretrained / "run" / "encoder" / "model.safetensors"
    out = tmp_path / "probe.json"
    options = [o for o in _options(pretrained / "data") if o.startswith(("paths.", "pretrain.")) and "optim" not in o]
    result = processes.run([sys.executable, str(script), str(weights), "--out", str(out), *options])
    assert result.returncode == 0, result.stderr
    expected = json.loads((pretrained / "run" / "metrics.json").read_text())["probe"]
    got = json.loads(out.read_text())["probe"]
    assert got["test_pixels"] == expected["test_pixels"] and got["train_pixels"] == expected["train_pixels"]
    for task in ("category", "colour"):
        assert got[task] == pytest.approx(expected[task], abs=0.5), task


def test_a_finished_run_is_skipped(pretrained) -> None:
    again = beacon("pretrain", *_options(pretrained / "data"), f"hydra.run.dir={pretrained / 'run'}")
    assert "metrics.json exists, skipping" in again.stdout


def test_sigkill_then_resume_gives_the_uninterrupted_encoder(pretrained, tmp_path) -> None:
    options = [*_options(pretrained / "data", steps=8), "checkpoint.every_n_steps=3"]
    beacon("pretrain", *options, f"hydra.run.dir={tmp_path / 'reference'}")
    run = tmp_path / "killed"
    command = [sys.executable, "-m", "beacon.pretrain", *options, f"hydra.run.dir={run}", "ckpt_path=last"]
    step = _kill_after_first_checkpoint(command, run, "pretrain", tmp_path / "killed.log")
    assert 0 < step < 8
    resumed = beacon("pretrain", *options, f"hydra.run.dir={run}", "ckpt_path=last")
    assert "pretrain: resuming" in resumed.stdout
    expected = load_file(tmp_path / "reference" / "encoder" / "model.safetensors")
    got = load_file(run / "encoder" / "model.safetensors")
    assert all(torch.equal(got[k], v) for k, v in expected.items())
    reference_curve = json.loads((tmp_path / "reference" / "metrics.json").read_text())["learning_curve"]
    assert json.loads((run / "metrics.json").read_text())["learning_curve"] == reference_curve


def test_ship_copies_the_encoder_into_a_zoo_under_its_name(pretrained, tmp_path) -> None:
    from beacon.pretrain import ship

    target = ship(pretrained / "run" / "encoder", "tiny-test", zoo_dir=tmp_path)
    assert zoo.card("tiny-test", tmp_path)["name"] == "tiny-test"
    shipped = zoo.verified_file("tiny-test", "model.safetensors", tmp_path)
    assert shipped == target / "model.safetensors"
    assert zoo.sha256(shipped) == zoo.sha256(pretrained / "run" / "encoder" / "model.safetensors")


def test_a_probe_on_houses_the_encoder_saw_is_refused(pretrained, tmp_path) -> None:
    command = [sys.executable, "-m", "beacon.pretrain", *_options(pretrained / "data"), f"hydra.run.dir={tmp_path}"]
    result = processes.run([*command, "pretrain.probe.train_set.first_scene=1"])
    assert result.returncode != 0 and "overlap the pretraining scenes 0..1" in result.stderr
    assert not (tmp_path / "metrics.json").exists()

"""The ``python -m beacon.*`` commands as Hydra apps (beacon.config.command, beacon.cli): what they refuse, Hydra's
flags, where they write, and a checkpoint evaluated on the data its run was trained on."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch
import yaml
from omegaconf import OmegaConf

from beacon.baselines.scoring import NAMES
from beacon.config import CONFIG_DIR
from tests import processes
from tests.lit.conftest import beacon
from tests.smoke_model import smoke_config, untrained_stage2

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes


def _fails(module: str, *arguments: str) -> str:
    """The stderr of ``python -m beacon.<module> ARGUMENTS``, which must exit non-zero."""
    result = processes.run([sys.executable, "-m", f"beacon.{module}", *arguments])
    assert result.returncode != 0, result.stdout[-2000:]
    return result.stderr


def test_an_option_a_command_does_not_take_is_refused(tmp_path) -> None:
    assert "Key 'splits' is not in struct" in _fails("eval", "ckpt=x.ckpt", "splits=val")
    # The model comes from the checkpoint: eval does not take the root config's model choices.
    assert "Could not override 'experiment'" in _fails("eval", "ckpt=x.ckpt", "experiment=full")
    assert "Key 'outt' is not in struct" in _fails("report", f"dir={tmp_path}", "outt=x")
    registry = _fails("registry", "json=true")  # no config at all: argparse's usage
    assert "usage: python -m beacon.registry [-h]" in registry and "unrecognized arguments: json=true" in registry


def test_an_option_a_component_does_not_take_is_refused_before_any_stage_trains(tmp_path) -> None:
    # full_image_foundation sets the timm branch's weights; swapping in the tiny CNN leaves them behind
    run = tmp_path / "run"
    message = _fails(
        "train",
        "experiment=full_image_foundation",
        "model/image_branch=tiny_cnn",
        f"hydra.run.dir={run}",
        "data.root=absent",
    )
    assert "model.image_branch: TinyCNNImageBranch takes no option weights" in message
    assert not (run / "stage1").exists()


def test_every_baseline_is_an_option_of_the_baseline_group() -> None:
    assert sorted(p.stem for p in (CONFIG_DIR / "baseline").glob("*.yaml")) == sorted(NAMES)


def test_hydras_flags_show_a_commands_options_and_their_defaults() -> None:
    assert yaml.safe_load(beacon("export", "--cfg", "job").stdout) == {"ckpt": None, "merge": False, "out": None}
    printed = yaml.safe_load(beacon("eval", "--cfg", "job", "split=train").stdout)
    assert {key: printed[key] for key in ("ckpt", "split", "out")} == {"ckpt": None, "split": "train", "out": None}
    assert printed["data"]["root"] == "${paths.data_dir}/procedural" and "model" not in printed
    help_text = beacon("report", "--help").stdout
    assert "python -m beacon.report is powered by Hydra" in help_text and "dir: null" in help_text


def test_eval_writes_where_hydra_is_told_and_hydra_writes_nothing_itself(tiny_dataset, tmp_path) -> None:
    here, run, sweep = tmp_path / "here", tmp_path / "run", tmp_path / "sweep"
    here.mkdir()
    beacon("data.verify", f"data.root={tiny_dataset}", cwd=here)  # a command that writes nothing
    beacon("eval", "baseline=straight_ahead", f"data.root={tiny_dataset}", f"hydra.run.dir={run}", cwd=here)
    assert sorted(p.name for p in run.iterdir()) == ["eval", "metrics.json"]  # no .hydra/, no log file
    assert not list(here.iterdir()), "nothing in the current directory: no outputs/, no runs/"
    baselines = "baseline=straight_ahead,random_traversable"
    beacon("eval", "-m", baselines, f"data.root={tiny_dataset}", f"hydra.sweep.dir={sweep}", cwd=here)
    jobs = {job: json.loads((sweep / job / "metrics.json").read_text())["provenance"]["baseline"] for job in "01"}
    assert jobs == {"0": "straight_ahead", "1": "random_traversable"} and not list(here.iterdir())


def _checkpoint_in_a_run(run: Path, data_root: Path) -> Path:
    """An untrained Stage-2 checkpoint where training writes it, beside the run's config.yaml naming its data."""
    cfg = smoke_config(f"data.root={data_root}")
    module = untrained_stage2(cfg)
    checkpoint = run / "stage2" / "checkpoints" / "last.ckpt"
    checkpoint.parent.mkdir(parents=True)
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, checkpoint)
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return checkpoint


def test_a_run_whose_data_is_gone_is_named_and_data_root_overrides_it(tiny_dataset, tmp_path) -> None:
    gone = tmp_path / "moved_away"
    checkpoint = _checkpoint_in_a_run(tmp_path / "run", gone)
    error = _fails("eval", f"ckpt={checkpoint}")
    assert f"trained on the dataset at {gone}" in error and "data.root=DIR" in error
    beacon("eval", f"ckpt={checkpoint}", f"data.root={tiny_dataset}")
    metrics = json.loads((tmp_path / "run" / "eval_val" / "metrics.json").read_text())  # the default folder
    assert metrics["val"]["count"] == 24  # the tiny dataset's val split

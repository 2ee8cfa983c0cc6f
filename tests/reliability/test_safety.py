"""Checkpoints cannot run code on the machine that loads them; checkpoint writes are atomic; a non-finite loss
stops training and keeps the last good checkpoint; data built for another setup is refused before training."""

from __future__ import annotations

import sys

import pytest
import torch

from beacon.lit.resume import AtomicCheckpointIO
from tests import processes


class _RunsACommand:
    """Unpickling this calls os.system — what a malicious checkpoint does."""

    def __init__(self, marker) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.marker}",)


def test_a_checkpoint_that_would_run_a_command_is_refused_and_nothing_runs(tmp_path) -> None:
    marker = tmp_path / "pwned"
    checkpoint = tmp_path / "evil.ckpt"
    torch.save(
        {"hyper_parameters": {"model_config": {}}, "state_dict": {}, "payload": _RunsACommand(marker)}, checkpoint
    )
    result = processes.run([sys.executable, "-m", "beacon.eval", f"ckpt={checkpoint}", f"data.root={tmp_path}"])
    assert result.returncode != 0 and "refused to load" in result.stderr, result.stderr[-2000:]
    assert not marker.exists(), "the payload ran"
    from beacon.safe_load import UnsafeCheckpointError, load_checkpoint

    with pytest.raises(UnsafeCheckpointError, match="weights_only=True"):
        load_checkpoint(checkpoint)
    assert not marker.exists()


def test_an_interrupted_checkpoint_write_leaves_the_previous_file_whole(tmp_path, monkeypatch) -> None:
    io = AtomicCheckpointIO()
    path = tmp_path / "last.ckpt"
    io.save_checkpoint({"global_step": 1, "w": torch.ones(3)}, path)

    def dies_half_way(obj, handle, *args, **kwargs):
        handle.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt  # what a kill in the middle of torch.save looks like from Python

    monkeypatch.setattr(torch, "save", dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        io.save_checkpoint({"global_step": 2, "w": torch.zeros(3)}, path)
    monkeypatch.undo()
    state = torch.load(path, weights_only=True)
    assert state["global_step"] == 1 and torch.equal(state["w"], torch.ones(3))
    assert [p.name for p in tmp_path.iterdir()] == ["last.ckpt"], "no temporary file left behind"


def test_a_non_finite_loss_stops_training_naming_the_batch_and_keeps_the_last_good_checkpoint(tmp_path) -> None:
    import lightning as L
    from lightning.pytorch.callbacks import ModelCheckpoint

    from beacon.data.datamodule import BeaconDataModule
    from beacon.lit.stages import NonFiniteLossError
    from tests.data.conftest import build_tiny
    from tests.smoke_model import untrained_stage2

    root = build_tiny(tmp_path / "data")
    data = BeaconDataModule(str(root), batch_size=4, num_workers=0)
    data.setup()
    module = untrained_stage2()
    loss = module.model.loss
    original = loss.terms
    calls = []

    def poisoned(*args, **kwargs):
        calls.append(1)
        terms = original(*args, **kwargs)
        return {name: value * float("nan") for name, value in terms.items()} if len(calls) == 3 else terms

    loss.terms = poisoned
    checkpoints = ModelCheckpoint(dirpath=tmp_path / "ckpt", save_last=True, every_n_train_steps=1)
    trainer = L.Trainer(
        accelerator="cpu", max_steps=10, logger=False, callbacks=[checkpoints], enable_progress_bar=False
    )
    # the message names each term of the loss with its value: here `full`'s one term
    with pytest.raises(
        NonFiniteLossError, match=r"loss is nan \(region nan\) at global step 2, batch 2 of epoch 0 \(samples \['"
    ):
        trainer.fit(module, train_dataloaders=data.train_dataloader())
    last = torch.load(tmp_path / "ckpt" / "last.ckpt", weights_only=True)
    assert last["global_step"] == 2
    assert all(torch.isfinite(t).all() for t in last["state_dict"].values() if t.is_floating_point())


def test_data_built_for_another_setup_is_refused_before_training(tmp_path) -> None:
    from beacon.config import compose
    from beacon.data import DatasetError
    from beacon.data.datamodule import BeaconDataModule
    from tests.data.conftest import build_tiny

    root = build_tiny(tmp_path / "data")
    data = BeaconDataModule(str(root))
    data.check_matches(compose([f"data.root={root}"]).data)
    other = compose([f"data.root={root}", "data.image_size=96", "data.grid.cell_m=0.1"]).data
    with pytest.raises(DatasetError, match=r"image_size: dataset 112, config 96; grid.cell_m: dataset 0.2, config 0.1"):
        data.check_matches(other)


def test_data_from_an_older_generator_is_flagged(tmp_path, monkeypatch) -> None:
    import json

    from beacon.config import compose
    from beacon.data.datamodule import BeaconDataModule
    from tests.data.conftest import build_tiny

    root = build_tiny(tmp_path / "data")
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["generator_version"] = "procedural-1"
    (root / "manifest.json").write_text(json.dumps(manifest))
    with pytest.warns(UserWarning, match="generator procedural-1, this code makes procedural-"):
        BeaconDataModule(str(root)).check_matches(compose([f"data.root={root}"]).data)

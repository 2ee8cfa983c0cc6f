"""Exact resume after a crash: where in the data a checkpoint was taken, the random state, and atomic writes.

- :class:`TrainingPosition` (a callback) counts the batches trained in the current epoch and stores them, the
  epoch and the Python / NumPy / torch random states in every checkpoint. Loading one moves the
  :class:`~beacon.data.sampler.ResumableShuffle` to the next unseen batch and restores the random states just
  before that batch trains, so dropout masks and data order continue as in an uninterrupted run.
- :class:`AtomicCheckpointIO` writes each checkpoint to a temporary file in the same folder, fsyncs it and renames
  it over the old one: a process killed while saving leaves the previous ``last.ckpt`` intact, never half a file.
"""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.plugins.io import TorchCheckpointIO

from beacon.data.sampler import ResumableShuffle

KEY = "beacon_training_position"


class TrainingPosition(L.Callback):
    """Put it before ``ModelCheckpoint`` in the callback list, so a checkpoint counts the batch it follows."""

    def __init__(self, sampler: ResumableShuffle, batch_size: int) -> None:
        self.sampler, self.batch_size = sampler, batch_size
        self.epoch, self.batches = 0, 0
        self._random_state: dict[str, Any] | None = None

    def on_train_epoch_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        if trainer.current_epoch != self.epoch:
            self.epoch, self.batches = trainer.current_epoch, 0

    def on_train_batch_start(self, trainer: L.Trainer, module: L.LightningModule, *args) -> None:
        if self._random_state is not None:
            random.setstate(self._random_state["python"])
            kind, keys, position, has_gauss, gauss = self._random_state["numpy"]
            np.random.set_state((kind, np.asarray(keys, dtype=np.uint32), position, has_gauss, gauss))
            torch.set_rng_state(self._random_state["torch"])
            self._random_state = None

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, *args) -> None:
        self.batches += 1

    def on_save_checkpoint(self, trainer: L.Trainer, module: L.LightningModule, checkpoint: dict) -> None:
        checkpoint[KEY] = {
            "epoch": self.epoch,
            "batches": self.batches,
            "python": random.getstate(),
            "numpy": _numpy_state(),
            "torch": torch.get_rng_state(),
        }

    def on_load_checkpoint(self, trainer: L.Trainer, module: L.LightningModule, checkpoint: dict) -> None:
        state = checkpoint.get(KEY)
        if state is None:
            return
        self.epoch, self.batches = int(state["epoch"]), int(state["batches"])
        self.sampler.resume(self.epoch, min(self.batches * self.batch_size, len(self.sampler)))
        self._random_state = state


def _numpy_state() -> list:
    """NumPy's global random state in plain types, so checkpoints stay loadable with ``weights_only=True``."""
    kind, keys, position, has_gauss, gauss = np.random.get_state()
    return [kind, keys.tolist(), int(position), int(has_gauss), float(gauss)]


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's torch checkpoint format, written atomically (temporary file, fsync, rename)."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with open(temporary, "wb") as handle:
                torch.save(checkpoint, handle)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temporary, path)
        finally:
            temporary.unlink(missing_ok=True)

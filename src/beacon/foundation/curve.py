"""A learning curve: a measurement every N optimiser steps and at the end, kept in checkpoints."""

from __future__ import annotations

from typing import Any

import lightning as L


class Curve(L.Callback):
    """Every ``every_n_steps`` optimiser steps (0: only at the end), ``measure(module)`` appended to ``points``
    as ``{"step": s, **measurement}``; carried in checkpoints, so a resumed run keeps its earlier points."""

    def __init__(self, every_n_steps: int) -> None:
        self.every_n_steps = every_n_steps
        self.points: list[dict[str, Any]] = []

    def measure(self, module: L.LightningModule) -> dict[str, Any]:
        raise NotImplementedError

    def _record(self, module: L.LightningModule, step: int) -> None:
        if self.points and self.points[-1]["step"] == step:
            return
        was_training = module.training
        module.eval()
        self.points.append({"step": step, **self.measure(module)})
        module.train(was_training)
        print(f"step {step}: " + ", ".join(f"{k} {v:.3g}" for k, v in self.points[-1].items() if k != "step"))

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, *args) -> None:
        if self.every_n_steps and trainer.global_step % self.every_n_steps == 0:
            self._record(module, trainer.global_step)

    def on_train_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._record(module, trainer.global_step)

    def state_dict(self) -> dict[str, Any]:
        return {"points": self.points}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.points = list(state_dict["points"])

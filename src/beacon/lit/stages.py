"""The two LightningModules. Each receives the resolved model config subtree and the grid, saves them in its
checkpoint (``save_hyperparameters``), and rebuilds its model from them — so a checkpoint rebuilds the exact model
without Hydra and without today's defaults.

- :class:`Stage1Module`: instruction tuning of the Ego-Aligned VLM with the language-modelling loss on the
  auto-derived Stage-1 answers.
- :class:`Stage2Module`: the affordance predictor; the BEV encoder and the post-fusion decoder (the head) learn at
  ``bev_lr_multiplier`` × the base learning rate (the head at ``head_lr_multiplier`` × when that is set);
  validation computes the navigation metrics.
"""

from __future__ import annotations

from typing import Any

import lightning as L
import torch
from omegaconf import OmegaConf

from beacon.data.stage1 import FORMS, in_form
from beacon.geometry import BEVGrid
from beacon.lit.schedule import warmup_cosine
from beacon.metrics import NavigationMetric
from beacon.models.composed import build_model, build_vlm
from beacon.models.loss.lm import LanguageModellingLoss


class NonFiniteLossError(FloatingPointError):
    """Training produced a NaN or infinite loss."""


class _Stage(L.LightningModule):
    def __init__(self, model_config: dict[str, Any], grid: dict[str, float], optim: dict[str, Any]) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.grid = BEVGrid(float(grid["extent_m"]), float(grid["cell_m"]))
        self.optim = optim

    def _checked(
        self, loss: torch.Tensor, batch: dict, batch_index: int, terms: dict[str, torch.Tensor] | None = None
    ) -> torch.Tensor:
        """The loss, or a NonFiniteLossError naming the step, the samples and the value of each of the loss's
        ``terms`` — raised before the backward pass, so no weight is touched and the last checkpoint stays the last
        good one."""
        if not torch.isfinite(loss):
            parts = ", ".join(f"{name} {term.item()}" for name, term in (terms or {}).items())
            raise NonFiniteLossError(
                f"{type(self).__name__}: loss is {loss.item()}{f' ({parts})' if parts else ''} at global step "
                f"{self.global_step}, batch {batch_index} "
                f"of epoch {self.current_epoch} (samples {batch['sample_id']}); the last good checkpoint is kept. "
                "trainer.detect_anomaly=true finds the operation that produced it."
            )
        return loss

    def _parameter_groups(self) -> list[dict[str, Any]]:
        return [{"params": [p for p in self.parameters() if p.requires_grad], "lr": self.optim["lr"]}]

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(self._parameter_groups(), weight_decay=float(self.optim["weight_decay"]))
        total = int(self.trainer.estimated_stepping_batches)
        scheduler = warmup_cosine(optimizer, int(self.optim["warmup_steps"]), total)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}


class Stage1Module(_Stage):
    """Stage 1: the VLM alone, LM loss on the answer tokens."""

    def __init__(self, model_config: dict[str, Any], grid: dict[str, float], optim: dict[str, Any]) -> None:
        super().__init__(model_config, grid, optim)
        self.vlm = build_vlm(OmegaConf.create(model_config), self.grid)
        self.loss = LanguageModellingLoss()
        self.answer_form = str(optim.get("answer_form", "paper"))
        if self.answer_form not in FORMS:
            raise ValueError(f"optim.stage1.answer_form must be one of {sorted(FORMS)}, got {self.answer_form!r}")

    def answers(self, batch: dict) -> list[str]:
        """The batch's Stage-1 answers in ``optim.stage1.answer_form`` (:data:`beacon.data.stage1.FORMS`)."""
        return [in_form(answer, self.answer_form) for answer in batch["stage1_answer"]]

    def training_step(self, batch: dict, batch_index: int) -> torch.Tensor:
        loss = self._checked(self.loss(self.vlm(batch, answers=self.answers(batch)), batch), batch, batch_index)
        self.log("stage1/loss", loss, prog_bar=True, batch_size=len(batch["instruction"]))
        return loss


class Stage2Module(_Stage):
    """Stage 2: the whole affordance predictor; validation logs GeoAcc / EucAcc / SIR."""

    def __init__(self, model_config: dict[str, Any], grid: dict[str, float], optim: dict[str, Any]) -> None:
        super().__init__(model_config, grid, optim)
        self.model = build_model(OmegaConf.create(model_config), self.grid)
        self.val_metric = NavigationMetric(self.grid.extent_m, self.grid.cell_m)

    def _parameter_groups(self) -> list[dict[str, Any]]:
        """The VLM (and the rest) at ``lr``; the BEV encoder at ``bev_lr_multiplier`` × ``lr``; the head at
        ``head_lr_multiplier`` × ``lr`` in a group of its own, or with the BEV encoder when that is null."""
        lr, bev_multiplier = float(self.optim["lr"]), float(self.optim["bev_lr_multiplier"])
        head_multiplier = self.optim.get("head_lr_multiplier")
        bev_encoder, head = self.model.bev_encoder, self.model.head
        if head_multiplier is None or head is None:
            fast = [([bev_encoder, head], bev_multiplier)]
        else:
            fast = [([bev_encoder], bev_multiplier), ([head], float(head_multiplier))]

        def parameters_of(modules: list[torch.nn.Module | None]) -> list[torch.nn.Parameter]:
            return [p for m in modules if m is not None for p in m.parameters() if p.requires_grad]

        fast_ids = {id(p) for modules, _ in fast for p in parameters_of(modules)}
        groups = [{"params": [p for p in self.parameters() if p.requires_grad and id(p) not in fast_ids], "lr": lr}]
        return groups + [{"params": parameters_of(modules), "lr": lr * multiplier} for modules, multiplier in fast]

    def training_step(self, batch: dict, batch_index: int) -> torch.Tensor:
        output = self.model(batch)
        terms = self.model.loss.terms(output.head, batch)
        loss = self._checked(sum(terms.values()), batch, batch_index, terms)
        size = len(batch["instruction"])
        self.log("stage2/loss", loss, prog_bar=True, batch_size=size)
        if len(terms) > 1:
            for name, term in terms.items():
                self.log(f"stage2/loss_{name}", term.detach(), batch_size=size)
        return loss

    def validation_step(self, batch: dict, batch_index: int) -> None:
        xy = self.model.predict_xy(self.model(batch))
        self.val_metric.update(xy, batch["target_xy"], batch["traversable"], batch["index"])

    def on_validation_epoch_end(self) -> None:
        scores = self.val_metric.compute()
        self.val_metric.reset()
        for key in ("geo_acc_mean", "euc_acc_mean", "sir"):
            self.log(f"val/{key}", scores[key])


#: Stage name (as in the config's ``stages`` list) -> its LightningModule.
STAGES: dict[str, type[L.LightningModule]] = {"stage1": Stage1Module, "stage2": Stage2Module}

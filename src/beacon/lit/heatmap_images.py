"""Heatmap pictures during Stage 2: a fixed handful of val samples, predicted at the start, every ``every_n_steps``
optimiser steps and at the end, drawn as one strip of BEV panels, saved as ``<stage>/images/step_<N>.png`` and logged to
the run's logger when it takes images (TensorBoard's ``add_image``, wandb's ``log_image``; CSV keeps the files).
At the end, each sample is also drawn in the full Figure-4 layout (``final_<k>.png``, as ``beacon.viz.predictions``).

Each panel (nearest-upscaled, row = +x forward, column = +y left as in docs/geometry.md): the predicted probability in
red (opacity 0.75 × p) over the traversable map (light grey; structure dark), the target region's outline in
green, the target cell yellow and the predicted cell blue.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import lightning as L
import numpy as np
import torch

from beacon.data.datamodule import collate
from beacon.geometry import BEVGrid

SCALE = 6


def panel(traversable: np.ndarray, probability: np.ndarray | None, region: np.ndarray, target_cell, pred_cell):
    """(G, G) maps and two (row, col) cells -> uint8 RGB (G·SCALE, G·SCALE, 3)."""
    base = np.where(traversable, 0.85, 0.25)[..., None].repeat(3, axis=2)
    if probability is not None:
        p = 0.75 * np.clip(probability, 0.0, 1.0)[..., None]  # at most 75% red, so the map stays readable
        base = base * (1.0 - p) + p * np.array([0.9, 0.1, 0.1])
    edge = region & ~(np.roll(region, 1, 0) & np.roll(region, -1, 0) & np.roll(region, 1, 1) & np.roll(region, -1, 1))
    base[edge] = (0.1, 0.7, 0.2)
    size = traversable.shape[0]
    for cell, colour in ((target_cell, (1.0, 0.8, 0.0)), (pred_cell, (0.1, 0.3, 1.0))):
        if 0 <= cell[0] < size and 0 <= cell[1] < size:
            base[cell[0], cell[1]] = colour
    image = (base * 255).astype(np.uint8)
    return image.repeat(SCALE, axis=0).repeat(SCALE, axis=1)


def strip(model, samples: Sequence[dict], grid: BEVGrid) -> np.ndarray:
    """The panels of ``samples`` side by side, 4 px apart: uint8 (G·SCALE, n·(G·SCALE + 4) − 4, 3)."""
    batch = collate(list(samples))
    with torch.no_grad():
        output = model(batch)
        pred = model.predict_xy(output).float()
    probabilities = output.head.probability()
    panels = []
    for k, sample in enumerate(samples):
        probability = probabilities[k].numpy() if probabilities is not None else None
        panels.append(
            panel(
                sample["traversable"],
                probability,
                sample["region_mask"],
                grid.xy_to_cell(torch.as_tensor(sample["target_xy"]).double()).tolist(),
                grid.xy_to_cell(pred[k].double()).tolist(),
            )
        )
    gap = np.full((panels[0].shape[0], 4, 3), 255, dtype=np.uint8)
    return np.concatenate([x for p in panels for x in (p, gap)][:-1], axis=1)


class HeatmapImages(L.Callback):
    """Stage 2 callback; ``samples`` are val samples from ``open_split`` (the first ones of each kind suit)."""

    def __init__(self, samples: Sequence[dict], folder: str | Path, every_n_steps: int) -> None:
        if every_n_steps < 1:
            raise ValueError(f"every_n_steps must be ≥ 1, got {every_n_steps}")
        self.samples = list(samples)
        self.folder = Path(folder)
        self.every_n_steps = every_n_steps
        self._last_step = -1

    def _draw(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        step = trainer.global_step
        if not trainer.is_global_zero or not self.samples or step == self._last_step:
            return
        self._last_step = step
        was_training = module.training
        module.eval()
        image = strip(module.model, self.samples, module.grid)
        module.train(was_training)
        self.folder.mkdir(parents=True, exist_ok=True)
        import matplotlib.pyplot as plt

        plt.imsave(self.folder / f"step_{step:06d}.png", image)
        for logger in trainer.loggers:
            if hasattr(logger, "log_image"):  # wandb
                logger.log_image(key="stage2/heatmaps", images=[image], step=step)
            elif hasattr(getattr(logger, "experiment", None), "add_image"):  # TensorBoard
                logger.experiment.add_image("stage2/heatmaps", image, step, dataformats="HWC")

    def on_train_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._draw(trainer, module)

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, *args) -> None:
        if trainer.global_step % self.every_n_steps == 0:
            self._draw(trainer, module)

    def on_train_end(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        self._draw(trainer, module)
        if trainer.is_global_zero:
            self._final_pictures(module)

    @torch.no_grad()
    def _final_pictures(self, module: L.LightningModule) -> None:
        """The same samples in the full Figure-4 layout (views + thresholded heatmap): ``final_<k>.png``."""
        from beacon.viz.heatmap_figure import render_prediction

        was_training = module.training
        module.eval()
        for k, sample in enumerate(self.samples):
            output = module.model(collate([sample]))
            probability = output.head.probability()
            render_prediction(
                sample,
                module.model.predict_xy(output)[0].float().numpy(),
                probability[0].numpy() if probability is not None else None,
                self.folder / f"final_{k}.png",
                title="end of Stage 2",
            )
        module.train(was_training)

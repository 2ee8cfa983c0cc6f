"""The best, median and worst cases of an evaluated split as pictures: ``eval/viz/{best,median,worst}.png``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from beacon.data.datamodule import collate
from beacon.viz.heatmap_figure import render_prediction

#: sample -> its (G, G) heatmap to draw, or None (a point head, or a baseline without one).
Heatmap = Callable[[dict], "np.ndarray | None"]


def model_heatmap(model) -> Heatmap:
    """The heatmap ``model`` predicts for one sample (:meth:`beacon.models.kinds.HeadOutput.probability`)."""

    @torch.no_grad()
    def heatmap(sample: dict) -> np.ndarray | None:
        probability = model(collate([sample])).head.probability()
        return None if probability is None else probability[0].numpy()

    return heatmap


def draw_cases(dataset, result: dict, folder: str | Path, heatmap: Heatmap | None = None) -> list[Path]:
    """Draw the samples of ``dataset`` with the smallest, median and largest error of a
    :func:`beacon.metrics.evaluation.predict`-style ``result`` into ``folder``; returns the files."""
    folder = Path(folder)
    error = torch.linalg.vector_norm(result["pred"] - result["target"], dim=1).numpy()
    order = np.argsort(error, kind="stable")
    written = []
    for name, index in (("best", order[0]), ("median", order[len(order) // 2]), ("worst", order[-1])):
        sample = dataset[int(index)]
        written.append(folder / f"{name}.png")
        render_prediction(
            sample,
            result["pred"][index].numpy(),
            heatmap(sample) if heatmap is not None else None,
            written[-1],
            title=f"{name}: error {error[index]:.2f} m",
        )
    return written

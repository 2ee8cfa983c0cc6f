"""``python -m beacon.viz.predictions ckpt=PATH [n=16] [split=val] [limit=0] [out=DIR] [data.root=DIR]``: a
trained model's predictions as pictures in the paper's Figure 4 layout, and a markdown index.

The split (its first ``limit`` samples; 0: all) is predicted and sorted by Euclidean error; ``n`` samples are
drawn, a third from the best end, a third around the median and a third from the worst end. Each picture shows the
four views with the predicted and target points projected where visible, and the BEV heatmap thresholded at 0.40
over the traversable map with the geodesic target region in green (:func:`beacon.viz.heatmap_figure.render_prediction`).
``out/index.md`` lists them with their instruction, error and whether the target is occluded.

The checkpoint is drawn on the data its run was trained on unless ``data=NAME`` or ``data.root=DIR`` is given (as
``beacon.eval``); ``out`` is, unless given, ``hydra.run.dir`` when that is given, else ``predictions/`` in the
checkpoint's run folder. A Hydra app of ``paths`` and ``data`` (conf/viz.predictions.yaml).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from torch.utils.data import Subset

from beacon.cli import checkpoint_data_root, output_dir
from beacon.config import command
from beacon.lit.checkpoint import stage2_and_split
from beacon.metrics.evaluation import predict
from beacon.safe_load import UnsafeCheckpointError
from beacon.viz.cases import model_heatmap
from beacon.viz.heatmap_figure import render_prediction


def choose(errors: np.ndarray, n: int) -> list[tuple[str, int]]:
    """(group, index) of ``n`` samples: a third best, a third around the median, the rest worst; no repeats."""
    order = np.argsort(errors, kind="stable")
    third = max(n // 3, 1)
    middle = len(order) // 2 - third // 2
    picks = [("best", i) for i in order[:third]]
    picks += [("median", i) for i in order[middle : middle + third]]
    picks += [("worst", i) for i in order[::-1][: max(n - 2 * third, 0)]]
    seen, chosen = set(), []
    for group, index in picks:
        if int(index) not in seen:
            seen.add(int(index))
            chosen.append((group, int(index)))
    return chosen


@torch.no_grad()
def render_predictions(model, dataset, out: str | Path, n: int = 16) -> Path:
    """Predict ``dataset``, draw ``n`` chosen samples into ``out`` and write ``out/index.md``; returns the index."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = predict(model, dataset)
    heatmap = model_heatmap(model)
    errors = torch.linalg.vector_norm(result["pred"] - result["target"], dim=1).numpy()
    header = "| # | group | sample | occluded | error (m) | instruction |"
    lines = ["# Predictions", "", header, "|---|---|---|---|---:|---|"]
    for rank, (group, index) in enumerate(choose(errors, n)):
        sample = dataset[index]
        probability = heatmap(sample)
        name = f"{rank:02d}_{group}.png"
        render_prediction(
            sample, result["pred"][index].numpy(), probability, out / name, title=f"{group}: {errors[index]:.2f} m"
        )
        occluded = "yes" if sample["occluded"] else "no"
        lines.append(
            f"| [{rank}]({name}) | {group} | {sample['sample_id']} | {occluded} | {errors[index]:.2f} | "
            f"{sample['instruction']} |"
        )
    index_path = out / "index.md"
    index_path.write_text("\n".join(lines) + "\n")
    return index_path


@command("viz.predictions")
def main(cfg: DictConfig) -> None:
    if not cfg.ckpt:
        raise SystemExit("usage: python -m beacon.viz.predictions ckpt=PATH [n=16] [split=val] [limit=0] [out=DIR]")
    checkpoint = Path(cfg.ckpt)
    root = checkpoint_data_root(cfg, checkpoint, "beacon.viz.predictions")
    try:
        module, dataset = stage2_and_split(checkpoint, root, cfg.split)
    except (UnsafeCheckpointError, FileNotFoundError, ValueError) as error:
        raise SystemExit(f"beacon.viz.predictions: {error}") from None
    if int(cfg.limit) > 0:
        dataset = _Limited(dataset, int(cfg.limit))
    out = output_dir(cfg.out, checkpoint.resolve().parents[2] / "predictions")
    print(f"wrote {render_predictions(module.model, dataset, out, int(cfg.n))}")


class _Limited(Subset):
    """The first ``limit`` samples of a split, keeping its ``grid``."""

    def __init__(self, dataset, limit: int) -> None:
        super().__init__(dataset, range(min(limit, len(dataset))))
        self.grid = dataset.grid


if __name__ == "__main__":
    main()

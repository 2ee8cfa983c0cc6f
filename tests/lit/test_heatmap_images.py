"""The training-time heatmap panels: colours on a hand-worked 4 × 4 map, and the strip's layout."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch

from beacon.geometry import BEVGrid
from beacon.lit.heatmap_images import SCALE, HeatmapImages, panel
from beacon.models.kinds import HeadOutput

GRID = BEVGrid(0.4, 0.2)  # G = 4


def test_panel_colours_a_hand_worked_map() -> None:
    traversable = np.ones((4, 4), dtype=bool)
    traversable[0, 0] = False
    probability = np.zeros((4, 4))
    probability[2, 1] = 1.0
    region = np.zeros((4, 4), dtype=bool)
    region[3, 3] = True
    image = panel(traversable, probability, region, target_cell=[1, 2], pred_cell=[2, 2])
    assert image.shape == (4 * SCALE, 4 * SCALE, 3) and image.dtype == np.uint8

    def at(i, j):
        return tuple(int(v) for v in image[i * SCALE + SCALE // 2, j * SCALE + SCALE // 2])

    assert at(0, 0) == (63, 63, 63)  # structure: dark grey
    assert at(0, 1) == (216, 216, 216)  # free, zero probability: light grey
    assert at(2, 1) == (226, 73, 73)  # probability 1: 75% red over light grey
    assert at(3, 3) == (25, 178, 51)  # the region's outline
    assert at(1, 2) == (255, 204, 0)  # target cell
    assert at(2, 2) == (25, 76, 255)  # predicted cell


def test_cells_outside_the_grid_are_not_drawn() -> None:
    traversable = np.ones((3, 3), dtype=bool)
    image = panel(traversable, None, np.zeros((3, 3), dtype=bool), target_cell=[-1, 0], pred_cell=[3, 5])
    assert (image == 216).all()


class _Model:
    """Predicts the cell (1, 1) with probability 1 at (2, 2): enough to exercise the callback without training."""

    def __call__(self, batch):
        logits = torch.full((len(batch["target_xy"]), 4, 4), -20.0)
        logits[:, 2, 2] = 20.0
        return SimpleNamespace(head=HeadOutput("heatmap", logits=logits))

    def predict_xy(self, output):
        return GRID.cell_to_xy(torch.tensor([1, 1])).float().expand(len(output.head.logits), 2)


class _Module(torch.nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.model, self.grid = _Model(), GRID


def _sample() -> dict:
    return {
        "rgb": np.zeros((4, 8, 8, 3), np.uint8),
        "depth": np.zeros((4, 8, 8), np.float32),
        "intrinsics": np.eye(3, dtype=np.float32)[None].repeat(4, 0),
        "cam_to_agent": np.eye(4, dtype=np.float32)[None].repeat(4, 0),
        "target_xy": GRID.cell_to_xy(torch.tensor([3, 0])).float().numpy(),
        "region_mask": np.zeros((4, 4), bool),
        "traversable": np.ones((4, 4), bool),
        "occluded": False,
        "index": 0,
        "grid_extent_m": GRID.extent_m,
        "grid_cell_m": GRID.cell_m,
        **{key: "x" for key in ("instruction", "stage1_answer", "sample_id", "scene_id", "family", "relation")},
    }


def test_callback_saves_pictures_and_logs_them_to_tensorboard_and_wandb(tmp_path, monkeypatch) -> None:
    from lightning.pytorch.loggers import TensorBoardLogger, WandbLogger
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    monkeypatch.setenv("WANDB_MODE", "offline")
    tensorboard = TensorBoardLogger(save_dir=str(tmp_path / "tb"), name="", version="")
    wandb = WandbLogger(save_dir=str(tmp_path / "wandb"), offline=True, project="beacon-test")
    callback = HeatmapImages([_sample(), _sample()], tmp_path / "images", every_n_steps=5)
    trainer = SimpleNamespace(global_step=0, is_global_zero=True, loggers=[tensorboard, wandb])
    module = _Module()
    callback.on_train_start(trainer, module)
    for step in range(1, 8):
        trainer.global_step = step
        callback.on_train_batch_end(trainer, module)
    callback.on_train_end(trainer, module)
    assert sorted(p.name for p in (tmp_path / "images").iterdir()) == [
        "final_0.png",
        "final_1.png",
        "step_000000.png",
        "step_000005.png",
        "step_000007.png",
    ]
    import matplotlib.pyplot as plt

    image = (plt.imread(tmp_path / "images" / "step_000005.png")[..., :3] * 255).round().astype(np.uint8)
    assert image.shape == (4 * SCALE, 2 * 4 * SCALE + 4, 3)
    assert tuple(image[1 * SCALE + 1, 1 * SCALE + 1]) == (25, 76, 255)  # predicted cell
    assert tuple(image[3 * SCALE + 1, 0 * SCALE + 1]) == (255, 204, 0)  # target cell
    tensorboard.finalize("success")
    events = EventAccumulator(str(tmp_path / "tb")).Reload()
    assert [e.step for e in events.Images("stage2/heatmaps")] == [0, 5, 7]
    wandb.experiment.finish()
    assert len(list((tmp_path / "wandb").rglob("stage2/heatmaps_*.png"))) == 3

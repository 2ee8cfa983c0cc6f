"""The VLM + point head baseline learns: on a handful of ego-direction samples (6) its loss falls by 10× (gradients
reach the head and the VLM; the smooth-L1 target is in metres)."""

from __future__ import annotations

import torch
from omegaconf import OmegaConf

from beacon.config import compose
from beacon.data import open_split
from beacon.data.datamodule import collate
from beacon.lit.stages import Stage2Module

SMALL_VLM = ("vision_width=32", "vision_layers=1", "text_width=64", "text_layers=1", "heads=2")


def test_the_point_head_overfits_a_handful_of_ego_samples(tiny_dataset) -> None:
    cfg = compose(["experiment=vlm_point_head", *(f"model.vlm.{option}" for option in SMALL_VLM)])
    split = open_split(tiny_dataset, "train")
    samples = [s for s in (split[i] for i in range(len(split))) if s["family"] == "ego"][:6]
    assert len(samples) == 6, "the tiny dataset has fewer than 6 ego samples"
    batch = collate(samples)
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    optim = OmegaConf.to_container(cfg.optim.stage2, resolve=True)
    module = Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, optim)
    optimiser = torch.optim.AdamW(module._parameter_groups(), weight_decay=float(optim["weight_decay"]))
    losses = []
    for _ in range(120):
        loss = module.model.loss(module.model(batch).head, batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    assert min(losses[-10:]) < losses[0] / 10, f"the loss did not fall 10×: {losses[0]:.3f} → {losses[-10:]}"
    predicted = module.model.predict_xy(module.model(batch)).detach()
    assert torch.linalg.vector_norm(predicted - batch["target_xy"], dim=-1).max() < 0.5  # metres, every sample

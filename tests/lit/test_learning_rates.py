"""Stage 2's learning rates: the VLM at the base rate, the BEV encoder at ``bev_lr_multiplier`` × it, the head at
``head_lr_multiplier`` × it when that is set (with the BEV encoder when it is null)."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from beacon.config import compose
from beacon.lit.stages import Stage2Module

SMALL_VLM = ("vision_width=32", "vision_layers=1", "text_width=64", "text_layers=1", "heads=2")


def test_each_part_learns_at_its_rate() -> None:
    cfg = compose(["experiment=full", *(f"model.vlm.{option}" for option in SMALL_VLM)])
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    model = OmegaConf.to_container(cfg.model, resolve=True)
    optim = {**OmegaConf.to_container(cfg.optim.stage2, resolve=True), "lr": 1e-3, "bev_lr_multiplier": 5.0}
    assert optim["head_lr_multiplier"] is None
    for head_multiplier, expected_head_lr in ((None, 5e-3), (2.0, 2e-3)):
        module = Stage2Module(model, grid, {**optim, "head_lr_multiplier": head_multiplier})
        groups = module._parameter_groups()
        # the layout an older checkpoint's optimiser state resumes into: two groups when null, three when set
        expected_rates = [1e-3, 5e-3] if head_multiplier is None else [1e-3, 5e-3, expected_head_lr]
        assert [group["lr"] for group in groups] == pytest.approx(expected_rates)
        rate = {id(p): group["lr"] for group in groups for p in group["params"]}
        assert len(rate) == sum(1 for p in module.parameters() if p.requires_grad)  # each parameter in one group
        parts = {"vlm": 1e-3, "bev_encoder": 5e-3, "head": expected_head_lr}
        for part, lr in parts.items():
            params = list(getattr(module.model, part).parameters())
            assert params and all(rate[id(p)] == pytest.approx(lr) for p in params if p.requires_grad), part

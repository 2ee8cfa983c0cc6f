"""The smoke experiment's model, untrained, on the BEV grid of the default data config: the grid of the datasets
tests build with ``tests.data.conftest.build_tiny`` (the ``tiny_dataset`` fixture). The smoke experiment itself
trains on a coarser grid (conf/experiment/smoke.yaml), so a test that evaluates or predicts with a smoke model on
such a dataset takes it from here."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from beacon.config import compose
from beacon.lit.stages import Stage2Module


def smoke_config(*overrides: str) -> DictConfig:
    """``experiment=smoke`` with the default data config's grid, then ``overrides``."""
    grid = compose([]).data.grid
    return compose(
        ["experiment=smoke", f"data.grid.extent_m={grid.extent_m}", f"data.grid.cell_m={grid.cell_m}", *overrides]
    )


def untrained_stage2(cfg: DictConfig | None = None) -> Stage2Module:
    """A freshly initialised Stage-2 module of ``cfg`` (default :func:`smoke_config`; the current torch seed draws
    its weights)."""
    cfg = smoke_config() if cfg is None else cfg
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    return Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2))

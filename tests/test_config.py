"""The Hydra spine composes, and run/sweep folders are named from the choices."""

from __future__ import annotations

import pytest
from hydra.errors import ConfigCompositionException
from hydra.utils import instantiate
from omegaconf import OmegaConf

from beacon.config import compose
from beacon.geometry import BEVGrid


def test_root_config_composes_and_resolves() -> None:
    cfg = compose()
    for group in ("paths", "trainer", "logger", "data", "model"):
        assert group in cfg, f"root config lacks the {group!r} group"
    resolved = OmegaConf.to_container(cfg.paths, resolve=True)
    assert resolved["runs_dir"].endswith("runs")
    grid = instantiate(cfg.data.grid)
    assert isinstance(grid, BEVGrid) and grid.size == 64


def test_run_name_follows_the_choices() -> None:
    cfg = compose(["+ablation=none", "seed=2", "experiment=base"], return_hydra_config=True)
    assert cfg.run_name == "base-none-s2"
    assert cfg.hydra.sweep.subdir == "base-none-s2"
    assert cfg.hydra.run.dir.endswith("-base-none-s2")


def test_scatter_backend_is_a_config_choice() -> None:
    assert compose().model.scatter._target_.endswith("TorchScatter")
    chosen = compose(["model/scatter=torch_scatter"]).model.scatter._target_
    assert chosen.endswith("TorchScatterExtension")


def test_unknown_option_names_the_available_ones() -> None:
    with pytest.raises(ConfigCompositionException, match="Available options"):
        compose(["+ablation=does_not_exist"])


def test_trainer_and_logger_configs_instantiate(tmp_path) -> None:
    cfg = compose()
    trainer_cfg = OmegaConf.to_container(cfg.trainer)
    trainer = instantiate(trainer_cfg, logger=False, enable_checkpointing=False, default_root_dir=str(tmp_path))
    assert trainer.max_epochs == cfg.trainer.max_epochs
    logger_cfg = OmegaConf.to_container(cfg.logger)
    logger_cfg["save_dir"] = str(tmp_path)
    logger = instantiate(logger_cfg)
    assert type(logger).__name__ == "CSVLogger"


def test_tensorboard_and_wandb_loggers_instantiate_offline(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("WANDB_MODE", "offline")
    for name in ("tensorboard", "wandb"):
        logger_cfg = OmegaConf.to_container(compose([f"logger={name}"]).logger, resolve=True)
        logger_cfg["save_dir"] = str(tmp_path / name)
        logger = instantiate(logger_cfg)
        logger.log_metrics({"stage2/loss": 0.5}, step=1)
        logger.finalize("success")
        if name == "wandb":
            logger.experiment.finish()  # a run left open would be reused by the next WandbLogger of this process
    assert any((tmp_path / "tensorboard").rglob("events.out.tfevents.*"))
    assert any((tmp_path / "wandb").rglob("*.wandb"))

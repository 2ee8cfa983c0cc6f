"""Composing the Hydra config tree from Python (tests, the doctor, notebooks)."""

from __future__ import annotations

from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

#: The repository's config tree.
CONFIG_DIR = Path(__file__).resolve().parents[2] / "conf"


def compose(overrides: list[str] | None = None, return_hydra_config: bool = False) -> DictConfig:
    """The root config with Hydra-style overrides, e.g. ``compose(["+ablation=none", "seed=1"])``."""
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return hydra_compose("config", overrides=overrides or [], return_hydra_config=return_hydra_config)

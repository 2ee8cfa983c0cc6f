"""The Hydra config tree: where it is, composing it from Python (tests, notebooks), and the commands' Hydra apps.

The tree is the package's ``beacon/conf`` folder: in the repository a link to the top-level ``conf/`` (so an editable
install reads the files being edited), in a wheel a copy of it (``pyproject.toml`` packages it).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import hydra
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

#: The config tree (the repository's ``conf/`` in a checkout).
CONFIG_DIR = (Path(__file__).parent / "conf").resolve()


def compose(overrides: list[str] | None = None, return_hydra_config: bool = False) -> DictConfig:
    """The root config with Hydra-style overrides, e.g. ``compose(["+ablation=none", "seed=1"])``."""
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return hydra_compose("config", overrides=overrides or [], return_hydra_config=return_hydra_config)


def command(name: str) -> Callable[[Callable[[DictConfig], None]], Callable[[], None]]:
    """Decorator: ``main(cfg)`` as the Hydra app whose primary config is ``conf/<name>.yaml``.

    Every ``python -m beacon.<name>`` command but ``beacon.train`` (``conf/config.yaml``) has one: the config groups
    it reads (``paths``, ``data``, or the whole root ``config``) and its own options with their defaults, under
    ``hydra: command`` (conf/hydra/command.yaml: Hydra writes nothing itself). So a key the command does not take is
    refused, and Hydra's flags work (``--cfg job``, ``--help``, ``-m``); :mod:`beacon.cli` has what else they share.
    """
    return hydra.main(config_path=str(CONFIG_DIR), config_name=name, version_base="1.3")

"""What the ``python -m beacon.*`` commands share beyond their Hydra app (:func:`beacon.config.command`): where a
command that writes files puts them (:func:`output_dir`) and the data a trained checkpoint is evaluated on
(:func:`checkpoint_data_root`)."""

from __future__ import annotations

from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

#: Overrides that choose the data; without one, a checkpoint is evaluated on the data its run was trained on.
DATA_KEYS = ("data", "data.root", "paths.data_dir", "paths.root_dir")


def given(*keys: str) -> bool:
    """Whether the command line sets one of ``keys`` (``key=...``, ``+key=...``, ``~key``, a group's ``key=NAME``)."""
    overrides = HydraConfig.get().overrides
    return any(o.split("=", 1)[0].lstrip("+~") in keys for o in (*overrides.task, *overrides.hydra))


def output_dir(out: str | None, default: str | Path) -> Path:
    """The folder a command writes into: ``out`` when given; else Hydra's (``hydra.run.dir=DIR``, or in a ``-m``
    sweep the job's folder); else the command's ``default``."""
    if out:
        return Path(out)
    if HydraConfig.get().mode == RunMode.MULTIRUN or given("hydra.run.dir"):
        return Path(HydraConfig.get().runtime.output_dir)
    return Path(default)


def checkpoint_data_root(cfg: DictConfig, checkpoint: Path, program: str) -> Path:
    """The dataset to evaluate ``checkpoint`` on: the one its run was trained on (``data.root`` in the run folder's
    ``config.yaml``, the checkpoint being ``<run>/<stage>/checkpoints/<file>``) unless the command line chooses the
    data (:data:`DATA_KEYS`); ``cfg.data.root`` for a checkpoint outside a run folder. Ends ``program`` with the
    override to use when the run's data is not there."""
    checkpoint = checkpoint.resolve()
    run_config = checkpoint.parents[2] / "config.yaml" if checkpoint.parent.name == "checkpoints" else None
    saved = OmegaConf.select(OmegaConf.load(run_config), "data.root") if run_config and run_config.is_file() else None
    if given(*DATA_KEYS) or saved is None:
        return Path(str(cfg.data.root))
    if not Path(str(saved)).is_dir():
        raise SystemExit(
            f"{program}: the run was trained on the dataset at {saved} ({run_config}), which is not there from this "
            "directory: choose the data with data.root=DIR (or data=NAME)"
        )
    return Path(str(saved))

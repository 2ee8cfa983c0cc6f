"""Loading a trained stage from its Lightning checkpoint.

The module is rebuilt from the config saved in the checkpoint (not from today's defaults) and the file is read with
``torch.load(weights_only=True)`` (:mod:`beacon.safe_load`): nothing in it is unpickled as code, and a file that
tries is refused.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L

from beacon.data.store import SplitDataset, open_split
from beacon.lit.stages import STAGES, Stage2Module
from beacon.safe_load import load_checkpoint


def load_stage(checkpoint: str | Path) -> L.LightningModule:
    """The Stage-1 or Stage-2 module of a checkpoint, rebuilt from its saved config, with its weights, in eval mode.

    Raises ValueError for a file that is not a beacon stage checkpoint (FileNotFoundError, UnsafeCheckpointError
    from :func:`beacon.safe_load.load_checkpoint`)."""
    state = load_checkpoint(checkpoint)
    if "hyper_parameters" not in state or "model_config" not in state["hyper_parameters"]:
        raise ValueError(f"{checkpoint} is not a beacon Lightning checkpoint (no saved model config)")
    stage = "stage2" if any(k.startswith("model.") for k in state["state_dict"]) else "stage1"
    module = STAGES[stage](**state["hyper_parameters"])
    module.load_state_dict(state["state_dict"])
    return module.eval()


def load_stage2(checkpoint: str | Path) -> Stage2Module:
    """:func:`load_stage` for a Stage-2 checkpoint; a Stage-1 one is refused (ValueError)."""
    module = load_stage(checkpoint)
    if not isinstance(module, Stage2Module):
        raise ValueError(f"{checkpoint} is a Stage-1 checkpoint; a Stage-2 one is needed")
    return module


def stage2_and_split(checkpoint: str | Path, root: str | Path, split: str) -> tuple[Stage2Module, SplitDataset]:
    """The checkpoint's Stage-2 module and split ``split`` of the dataset at ``root`` to evaluate it on; ValueError
    when that dataset was built on another grid than the checkpoint's."""
    module = load_stage2(checkpoint)
    dataset = open_split(root, split)
    saved = (module.grid.extent_m, module.grid.cell_m)
    if (float(dataset.grid["extent_m"]), float(dataset.grid["cell_m"])) != saved:
        raise ValueError(
            f"the dataset at {root} uses grid {dataset.grid}, the checkpoint {saved}: "
            "use data built with the checkpoint's grid"
        )
    return module, dataset

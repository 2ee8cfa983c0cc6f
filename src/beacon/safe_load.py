"""Reading checkpoints and weight files without running code: ``torch.load(weights_only=True)`` only, with a
clear refusal when a file holds anything but tensors and plain containers (a pickled object could execute a
command while it is unpickled; beacon never lets it)."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import torch


class UnsafeCheckpointError(RuntimeError):
    """A checkpoint asked to unpickle something other than tensors and plain Python containers."""


def load_checkpoint(path: str | Path) -> Any:
    """The content of a torch checkpoint on the CPU; refuses pickled code with :class:`UnsafeCheckpointError`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        first_line = str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__
        raise UnsafeCheckpointError(
            f"refused to load {path}: it holds objects other than tensors and plain containers, which could run "
            f"code when unpickled ({first_line}). beacon reads checkpoints with weights_only=True only; re-save the "
            "weights as a state_dict or safetensors if you trust the file's source."
        ) from None

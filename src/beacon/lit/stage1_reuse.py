"""Stage 1 reused across the jobs of a sweep: one instruction tuning for every row that shares it.

Stage 1 trains the Ego-Aligned VLM alone (``model.vlm``, ``model.pos3d``) with ``optim.stage1`` on the dataset's
Stage-1 samples; nothing of the BEV encoder, the decoder or Stage 2 enters it. Most ablation rows (and ``make
demo``'s two models) differ in Stage 2 only, so a sweep would train the same Stage 1 once per job. A job about to
train Stage 1 first looks in its sibling job folders (the other jobs of its sweep, or the other runs under the same
parent folder) for a finished Stage 1 of the same :func:`stage1_recipe`; it then copies that checkpoint into its own
``stage1/checkpoints/last.ckpt`` and restores it instead of training (docs/reliability.md).

The recipe is everything that can change what Stage 1 computes, down to the bit: its model and optimiser config,
the seed, the trainer's numerics, the data config and the dataset's fingerprint, the source exactly (its commit and
any uncommitted change, :func:`beacon.provenance.source_state`; an installed wheel never shares), the torch version
and its thread count (a reduction's order changes every float).
Pretrained weights the VLM loads from outside the repository are named by their path, not hashed. A finished Stage 1
writes its recipe to ``stage1/recipe.json`` beside its checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from beacon.data.builder import WHERE_AND_HOW_FAST
from beacon.data.store import manifest_fingerprint

RECIPE_FILE = "recipe.json"
#: Trainer keys that do not change what a stage computes.
TRAINER_DISPLAY_ONLY = ("enable_progress_bar", "log_every_n_steps")
#: Loader keys that do not change which samples a batch holds or their order.
LOADER_SPEED_ONLY = ("num_workers", "build_if_missing")


def stage1_recipe(cfg: DictConfig, source: str | None) -> dict[str, Any] | None:
    """What Stage 1 of the job ``cfg`` computes from (module docstring), with its ``sha256``; None when it cannot be
    shared: no Stage 1, no ``source`` state (:func:`beacon.provenance.source_state`: not a checkout) or no built
    dataset."""
    if "stage1" not in cfg.stages or source is None:
        return None
    fingerprint = manifest_fingerprint(str(cfg.data.root))
    if fingerprint is None:
        return None
    data = OmegaConf.to_container(cfg.data, resolve=True)
    for key in WHERE_AND_HOW_FAST:
        data.pop(key, None)
    for key in LOADER_SPEED_ONLY:
        data.get("loader", {}).pop(key, None)
    trainer = OmegaConf.to_container(cfg.trainer, resolve=True)
    for key in TRAINER_DISPLAY_ONLY:
        trainer.pop(key, None)
    recipe = {
        "model": {kind: OmegaConf.to_container(cfg.model[kind], resolve=True) for kind in ("vlm", "pos3d")},
        "optim": OmegaConf.to_container(cfg.optim.stage1, resolve=True),
        "seed": int(cfg.seed),
        "trainer": trainer,
        "data": data,
        "data_fingerprint": fingerprint,
        "source": source,
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
    }
    recipe["sha256"] = hashlib.sha256(json.dumps(recipe, sort_keys=True, default=str).encode()).hexdigest()
    return recipe


def forget_stage1(run_dir: Path) -> None:
    """Unmark ``run_dir``'s Stage 1 before it trains again: its checkpoint is about to change, maybe with another
    recipe (``stage1_reuse=false`` records none), and a sibling must not take it meanwhile."""
    (run_dir / "stage1" / RECIPE_FILE).unlink(missing_ok=True)


def record_stage1(run_dir: Path, recipe: dict[str, Any]) -> None:
    """Mark ``run_dir``'s Stage 1 as finished with ``recipe`` (written atomically, after its last checkpoint)."""
    path = run_dir / "stage1" / RECIPE_FILE
    partial = path.with_suffix(".json.partial")
    partial.write_text(json.dumps(recipe, indent=2, sort_keys=True, default=str) + "\n")
    partial.replace(path)


def finished_stage1_like(run_dir: Path, recipe: dict[str, Any]) -> Path | None:
    """The ``stage1`` folder of a sibling of ``run_dir`` whose finished Stage 1 has ``recipe`` (the first by name),
    or None."""
    parent = run_dir.resolve().parent
    if not parent.is_dir():
        return None
    for sibling in sorted(p for p in parent.iterdir() if p.is_dir() and p != run_dir.resolve()):
        stage1 = sibling / "stage1"
        try:
            written = json.loads((stage1 / RECIPE_FILE).read_text())
        except (OSError, ValueError):
            continue
        if written.get("sha256") == recipe["sha256"] and (stage1 / "checkpoints" / "last.ckpt").is_file():
            return stage1
    return None


def adopt_stage1(source: Path, run_dir: Path) -> Path:
    """Copy the finished Stage 1 checkpoint of ``source`` (a ``stage1`` folder) into ``run_dir``; its path there."""
    target = run_dir / "stage1" / "checkpoints" / "last.ckpt"
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".ckpt.partial")
    shutil.copyfile(source / "checkpoints" / "last.ckpt", partial)
    partial.replace(target)
    return target

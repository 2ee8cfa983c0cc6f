"""``python -m beacon.train experiment=full [overrides]``: run the configured stages, then evaluate.

Stage 1 (instruction tuning) and Stage 2 (affordance prediction) run in the order of ``stages``; Stage 2
initialises the VLM (LoRA, projector, E3D, the new token embeddings — all of its state) from Stage 1. The final
model is evaluated on val (full set and occluded subset). The run folder (``runs/<date>/<time>-<run_name>``, or
the sweep's job folder) receives ``config.yaml``, ``stage1/`` and ``stage2/`` (Lightning checkpoints under
``checkpoints/``, the small export under ``export/``, the logger's files; Stage 2 also heatmap pictures under
``images/``), ``metrics.json`` and ``eval/``, and a one-screen summary is printed. Under ``trainer=ddp`` every
rank trains and evaluates its share; rank 0 writes. A job whose ``metrics.json`` exists is skipped,
so a sweep can be resumed; ``ckpt_path=last`` (with the run's ``hydra.run.dir``) resumes each stage from its
``last.ckpt``.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from lightning.fabric.plugins.environments import SLURMEnvironment
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf
from rich.console import Console

from beacon.config import CONFIG_DIR
from beacon.data.datamodule import BeaconDataModule
from beacon.lit.export import export
from beacon.lit.heatmap_images import HeatmapImages
from beacon.lit.resume import AtomicCheckpointIO, TrainingPosition
from beacon.lit.stage1_reuse import adopt_stage1, finished_stage1_like, forget_stage1, record_stage1, stage1_recipe
from beacon.lit.stages import STAGES
from beacon.metrics.evaluation import evaluate, provenance, table
from beacon.models.composed import check_composition
from beacon.provenance import git_commit, source_state
from beacon.viz.cases import draw_cases, model_heatmap


def image_samples(dataset, count: int) -> list[dict]:
    """``count`` val samples from different observations where possible, half of them occluded where the split has
    them, the same every run (for HeatmapImages)."""
    records = dataset.records()
    first_of_observation: dict[tuple[str, bool], int] = {}
    for i, r in enumerate(records):
        first_of_observation.setdefault((r["observation_id"], bool(r["occluded"])), i)
    spread = sorted(first_of_observation.values())
    occluded = [i for i in spread if records[i]["occluded"]][: count // 2]
    visible = [i for i in spread if not records[i]["occluded"]][: count - len(occluded)]
    return [dataset[i] for i in sorted(occluded + visible)]


def _refuse_ddp_in_local_sweep(cfg: DictConfig) -> None:
    """Lightning's DDP launcher re-runs the command line once per extra device: in a local Hydra multirun that
    would start the whole sweep again in every child. Cluster launchers create the processes themselves."""
    devices = cfg.trainer.get("devices", 1)
    several = devices == -1 or devices == "auto" or (isinstance(devices, int) and devices > 1)
    strategy = str(cfg.trainer.get("strategy", ""))
    external = "LOCAL_RANK" in os.environ or SLURMEnvironment.detect()  # torchrun / SLURM started the processes
    if several and "ddp" in strategy and HydraConfig.get().mode == RunMode.MULTIRUN and not external:
        raise ValueError(
            "trainer=ddp inside a local multirun (-m) is not supported: Lightning would re-launch the whole sweep in "
            "every DDP child. Sweep with a cluster launcher (hydra/launcher=slurm), or run the rows one by one."
        )


def run(cfg: DictConfig, run_dir: Path) -> dict | None:
    """Train the configured stages into ``run_dir`` and evaluate; None when the job was already finished.

    Under DDP every rank runs this function; global rank 0 alone writes files and prints.
    """
    if (run_dir / "metrics.json").is_file():
        print(f"{run_dir}: metrics.json exists, skipping (delete it to re-run)")
        return None
    commit = git_commit()  # the source as this process found it, before anything ran
    stages = list(cfg.stages)
    if not stages or stages[-1] != "stage2" or any(s not in STAGES for s in stages):
        raise ValueError(f"stages must be [stage1, stage2] or [stage2], got {stages}")
    check_composition(cfg.model)  # a model that cannot be built is refused before Stage 1 trains
    if rank_zero_only.rank == 0:
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    data = BeaconDataModule(
        str(cfg.data.root),
        num_workers=int(cfg.data.loader.num_workers),
        build_if_missing=bool(cfg.data.loader.build_if_missing),
        build_config=cfg.data,
        seed=int(cfg.seed),
        observation_group=int(cfg.data.loader.observation_group),
    )
    data.prepare_data()
    data.check_matches(cfg.data)
    data.setup()
    model_config = OmegaConf.to_container(cfg.model, resolve=True)
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    vlm_state = None
    trained: list[dict[str, Any]] = []
    # a sweep's jobs with the same Stage 1 train it once (beacon.lit.stage1_reuse); one process only
    recipe = stage1_recipe(cfg, source_state()) if cfg.stage1_reuse and cfg.trainer.get("devices", 1) == 1 else None
    for stage in stages:
        # Seeded per stage: a stage's initialisation and randomness do not depend on whether the previous stage
        # trained in this process or was restored from its checkpoint (exact resume).
        L.seed_everything(int(cfg.seed), workers=True)
        # Likewise its data order starts at its own first batch: restoring a finished Stage 1 leaves the shared
        # sampler at Stage 1's position, which a Stage 2 started afresh must not inherit.
        data.train_sampler.resume(0, 0)
        optim = OmegaConf.to_container(cfg.optim[stage], resolve=True)
        data.batch_size = int(optim["batch_size"])
        module = STAGES[stage](model_config, grid, optim)
        if stage == "stage2" and vlm_state is not None:
            module.model.vlm.load_state_dict(vlm_state)
        checkpoints = ModelCheckpoint(
            dirpath=run_dir / stage / "checkpoints",
            save_last=True,
            every_n_train_steps=int(cfg.checkpoint.every_n_steps) or None,
        )
        position = TrainingPosition(data.train_sampler, int(optim["batch_size"]))
        callbacks: list[L.Callback] = [position, checkpoints]  # position first: a checkpoint counts its batch
        if stage == "stage2" and cfg.train_images.every_n_steps:
            samples = image_samples(data.splits["val"], int(cfg.train_images.samples))
            callbacks.append(HeatmapImages(samples, run_dir / stage / "images", int(cfg.train_images.every_n_steps)))
        trainer = instantiate(
            cfg.trainer,
            max_steps=int(optim["max_steps"]),
            default_root_dir=str(run_dir / stage),
            logger=instantiate(cfg.logger, save_dir=str(run_dir / stage)),
            callbacks=callbacks,
            plugins=[AtomicCheckpointIO()],
            use_distributed_sampler=False,  # ResumableShuffle shards across ranks itself
            limit_val_batches=0,
            num_sanity_val_steps=0,
        )
        last = run_dir / stage / "checkpoints" / "last.ckpt"
        resume = str(last) if cfg.ckpt_path == "last" and last.is_file() else None
        if resume is not None and trainer.is_global_zero:
            print(f"{stage}: resuming from {last}")
        reused = None
        if stage == "stage1" and trainer.is_global_zero:
            forget_stage1(run_dir)
            if recipe is not None and resume is None:
                reused = finished_stage1_like(run_dir, recipe)
            if reused is not None:
                resume = str(adopt_stage1(reused, run_dir))
                print(f"stage1: reusing the finished Stage 1 of {reused.parent} (the same recipe, stage1/recipe.json)")
        started = time.perf_counter()
        trainer.fit(module, train_dataloaders=data.train_dataloader(), ckpt_path=resume, weights_only=True)
        trainer.save_checkpoint(last, weights_only=False)  # the full state at the end of the stage
        if trainer.global_step < int(optim["max_steps"]) and not trainer.interrupted:
            warnings.warn(
                f"{stage} stopped at step {trainer.global_step} of optim.{stage}.max_steps={optim['max_steps']}: "
                f"trainer.max_epochs={cfg.trainer.max_epochs} ended it first (-1 lets max_steps decide)",
                stacklevel=1,
            )
        loss = trainer.callback_metrics.get(f"{stage}/loss")
        trained.append(
            {
                "stage": stage,
                "steps": trainer.global_step,
                "seconds": time.perf_counter() - started,
                "loss": float(loss) if loss is not None else float("nan"),
                "checkpoint": str(last),
                "devices": trainer.world_size,
                "reused": reused,
            }
        )
        if trainer.is_global_zero:
            export(module, run_dir / stage / "export")
        if stage == "stage1":
            vlm_state = module.vlm.state_dict()
            if recipe is not None and not trainer.interrupted and trainer.is_global_zero:
                record_stage1(run_dir, recipe)
    metrics, result = evaluate(
        module.model,
        data.splits["val"],
        run_dir,
        provenance(model_config, Path(str(cfg.data.root)), last, commit=commit),
    )
    if rank_zero_only.rank == 0:
        draw_cases(data.splits["val"], result, run_dir / "eval" / "viz", model_heatmap(module.model))
        print_summary(cfg, run_dir, trained, metrics)
    return metrics


def print_summary(cfg: DictConfig, run_dir: Path, trained: list[dict[str, Any]], metrics: dict[str, Any]) -> None:
    """The one-screen end of a run: what trained how long, the metrics, per family, and where the files are."""
    console = Console(width=None if sys.stdout.isatty() else 120)
    console.rule(f"beacon · {cfg.experiment_name} / {cfg.ablation_name} · seed {cfg.seed}")
    console.print(f"run folder  {run_dir}")
    for t in trained:
        where = Path(t["checkpoint"]).relative_to(run_dir) if t["checkpoint"] else "-"
        if t["reused"] is not None:
            console.print(f"{t['stage']:<7} {t['steps']:>5} steps reused from {t['reused']}   {where}")
            continue
        console.print(
            f"{t['stage']:<7} {t['steps']:>5} steps on {t['devices']} device(s) in {t['seconds']:6.1f} s, "
            f"last loss {t['loss']:.4f}   {where}"
        )
    console.print()
    console.print(table(metrics), markup=False)
    pictures = " · stage2/images/" if (run_dir / "stage2" / "images").is_dir() else ""
    console.print(f"files       metrics.json · eval/{{predictions.jsonl,table.md,viz/}}{pictures} · <stage>/export/")
    console.print(f"evaluate    python -m beacon.eval ckpt={run_dir / 'stage2' / 'checkpoints' / 'last.ckpt'}")
    console.rule()


@hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    _refuse_ddp_in_local_sweep(cfg)
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()

"""``python -m beacon.train experiment=full [overrides]``: run the configured stages, then evaluate.

Stage 1 (instruction tuning) and Stage 2 (affordance prediction) run in the order of ``stages``; Stage 2
initialises the VLM (LoRA, projector, E3D, the new token embeddings — all of its state) from Stage 1. The final
model is evaluated on val (full set and occluded subset). The run folder (``runs/<date>/<time>-<run_name>``, or
the sweep's job folder) receives ``config.yaml``, ``stage1/`` and ``stage2/`` (Lightning checkpoints under
``checkpoints/`` and CSV logs), ``metrics.json`` and ``eval/``. A job whose ``metrics.json`` exists is skipped,
so a sweep can be resumed; ``ckpt_path=last`` (with the run's ``hydra.run.dir``) resumes each stage from its
``last.ckpt``.
"""

from __future__ import annotations

from pathlib import Path

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf

from beacon.config import CONFIG_DIR
from beacon.data.datamodule import BeaconDataModule
from beacon.evaluate import evaluate, provenance, table
from beacon.lit.stages import Stage1Module, Stage2Module

STAGES = {"stage1": Stage1Module, "stage2": Stage2Module}


def run(cfg: DictConfig, run_dir: Path) -> dict | None:
    """Train the configured stages into ``run_dir`` and evaluate; None when the job was already finished."""
    if (run_dir / "metrics.json").is_file():
        print(f"{run_dir}: metrics.json exists, skipping (delete it to re-run)")
        return None
    stages = list(cfg.stages)
    if not stages or stages[-1] != "stage2" or any(s not in STAGES for s in stages):
        raise ValueError(f"stages must be [stage1, stage2] or [stage2], got {stages}")
    L.seed_everything(int(cfg.seed), workers=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    data = BeaconDataModule(
        str(cfg.data.root),
        num_workers=int(cfg.data.loader.num_workers),
        build_if_missing=bool(cfg.data.loader.build_if_missing),
        build_config=cfg.data,
    )
    data.prepare_data()
    data.setup()
    model_config = OmegaConf.to_container(cfg.model, resolve=True)
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    vlm_state = None
    for stage in stages:
        optim = OmegaConf.to_container(cfg.optim[stage], resolve=True)
        data.batch_size = int(optim["batch_size"])
        module = STAGES[stage](model_config, grid, optim)
        if stage == "stage2" and vlm_state is not None:
            module.model.vlm.load_state_dict(vlm_state)
        checkpoints = ModelCheckpoint(dirpath=run_dir / stage / "checkpoints", save_last=True)
        trainer = instantiate(
            cfg.trainer,
            max_steps=int(optim["max_steps"]),
            default_root_dir=str(run_dir / stage),
            logger=instantiate(cfg.logger, save_dir=str(run_dir / stage)),
            callbacks=[checkpoints],
            limit_val_batches=0,
            num_sanity_val_steps=0,
        )
        last = run_dir / stage / "checkpoints" / "last.ckpt"
        resume = str(last) if cfg.ckpt_path == "last" and last.is_file() else None
        if resume is not None:
            print(f"{stage}: resuming from {last}")
        trainer.fit(module, train_dataloaders=data.train_dataloader(), ckpt_path=resume)
        if stage == "stage1":
            vlm_state = module.vlm.state_dict()
    metrics = evaluate(
        module.model,
        data.splits["val"],
        run_dir,
        provenance(model_config, Path(str(cfg.data.root)), Path(checkpoints.last_model_path or "")),
    )
    print(f"\n{cfg.experiment_name} / {cfg.ablation_name} (seed {cfg.seed}) — {run_dir}\n{table(metrics)}")
    return metrics


@hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()

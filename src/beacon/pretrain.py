"""``python -m beacon.pretrain [pretrain=image_encoder] [ship=NAME] [overrides]``: Stage 0, the tiny foundation.

Renders (or reads from ``paths.data_dir/pretrain/``) the pretraining set and the probe's two sets
(:mod:`beacon.foundation.render_set`), trains the image encoder on dense labels
(:mod:`beacon.foundation.image_encoder`) with a learning curve on the probe's test set, then scores it with the
linear probe. The run folder (``runs/<date>/<time>-pretrain-<name>-s<seed>``, or ``hydra.run.dir``) receives
``config.yaml``, ``pretrain/`` (Lightning checkpoints, the logger's files), ``encoder/`` (``model.safetensors``
with the architecture in its metadata, ``card.json``, ``README.md``) and ``metrics.json``. ``ship=NAME`` copies
``encoder/`` into ``src/beacon/zoo/NAME/``, where ``image_branch=timm`` finds it as ``weights: NAME``. A run
whose ``metrics.json`` exists is skipped; ``ckpt_path=last`` resumes from ``pretrain/checkpoints/last.ckpt``.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf
from safetensors.torch import save_file
from torch.utils.data import DataLoader

from beacon import zoo
from beacon.config import CONFIG_DIR
from beacon.data.sampler import ResumableShuffle
from beacon.foundation.image_encoder import (
    DenseImages,
    ImageEncoderPretraining,
    LearningCurve,
    features_and_labels,
    linear_probe,
)
from beacon.foundation.render_set import SetSpec, load_or_render
from beacon.lit.resume import AtomicCheckpointIO, TrainingPosition
from beacon.provenance import git_commit


def _spec(node: DictConfig) -> SetSpec:
    return SetSpec(**OmegaConf.to_container(node, resolve=True))


def ship(encoder_dir: Path, name: str, zoo_dir: Path = zoo.ZOO_DIR) -> Path:
    """Copy a run's ``encoder/`` folder into the zoo as ``name``, its card renamed. The new folder is complete
    before it replaces a previous one (a crash leaves the old folder or the new one, never half of either)."""
    target, staging, old = zoo_dir / name, zoo_dir / f".{name}.staging", zoo_dir / f".{name}.old"
    for leftover in (staging, old):
        shutil.rmtree(leftover, ignore_errors=True)
    shutil.copytree(encoder_dir, staging)
    card = {k: v for k, v in json.loads((staging / zoo.CARD).read_text()).items() if k != "files"}
    zoo.write_card(staging, {**card, "name": name, "shipped_from_run": encoder_dir.parent.name})
    if target.exists():
        target.rename(old)
    staging.rename(target)
    shutil.rmtree(old, ignore_errors=True)
    print(f"shipped {target}")
    return target


def run(cfg: DictConfig, run_dir: Path) -> dict[str, Any] | None:
    """Pretrain into ``run_dir``, probe, export the encoder (and ship it with ``cfg.ship``); None when done already."""
    if (run_dir / "metrics.json").is_file():
        print(f"{run_dir}: metrics.json exists, skipping (delete it to re-run)")
        if cfg.ship:
            ship(run_dir / "encoder", str(cfg.ship))
        return None
    commit = git_commit()  # the source as this process found it, before anything ran
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    spec = cfg.pretrain
    cache = Path(str(cfg.paths.data_dir)) / "pretrain"
    specs = {
        "train": _spec(spec.train_set),
        "probe_train": _spec(spec.probe.train_set),
        "probe_test": _spec(spec.probe.test_set),
    }
    train, probe = specs["train"], specs["probe_train"]
    seen = range(train.first_scene, train.first_scene + train.scenes)
    if (
        probe.split == train.split
        and probe.seed == train.seed
        and set(seen) & set(range(probe.first_scene, probe.first_scene + probe.scenes))
    ):
        raise ValueError(
            f"the probe's train scenes {probe.first_scene}..{probe.first_scene + probe.scenes - 1} overlap the "
            f"pretraining scenes {seen.start}..{seen.stop - 1} of split {train.split!r}: the probe must see houses "
            "the encoder never saw (pretrain.probe.train_set.first_scene)"
        )
    sets = {name: load_or_render(s, cache, int(cfg.workers)) for name, s in specs.items()}

    L.seed_everything(int(cfg.seed), workers=True)
    optim = OmegaConf.to_container(spec.optim, resolve=True)
    module = ImageEncoderPretraining(OmegaConf.to_container(spec.encoder, resolve=True), optim)
    images = DenseImages(sets["train"], flip=True)
    sampler = ResumableShuffle(len(images), int(cfg.seed))
    loader = DataLoader(images, batch_size=int(optim["batch_size"]), sampler=sampler, drop_last=True)
    probe_test = DenseImages(sets["probe_test"])  # the learning curve's set and the probe's test set
    curve = LearningCurve(probe_test, int(spec.curve_every_n_steps))
    stage_dir = run_dir / "pretrain"
    trainer = instantiate(
        cfg.trainer,
        max_steps=int(optim["max_steps"]),
        default_root_dir=str(stage_dir),
        logger=instantiate(cfg.logger, save_dir=str(stage_dir)),
        callbacks=[
            TrainingPosition(sampler, int(optim["batch_size"])),
            ModelCheckpoint(
                dirpath=stage_dir / "checkpoints",
                save_last=True,
                every_n_train_steps=int(cfg.checkpoint.every_n_steps) or None,
            ),
            curve,
        ],
        plugins=[AtomicCheckpointIO()],
        use_distributed_sampler=False,
        limit_val_batches=0,
        num_sanity_val_steps=0,
    )
    last = stage_dir / "checkpoints" / "last.ckpt"
    resume = str(last) if cfg.ckpt_path == "last" and last.is_file() else None
    if resume is not None:
        print(f"pretrain: resuming from {last}")
    started = time.perf_counter()
    trainer.fit(module, train_dataloaders=loader, ckpt_path=resume, weights_only=True)
    trainer.save_checkpoint(last, weights_only=False)
    seconds = time.perf_counter() - started

    probe = linear_probe(
        features_and_labels(module.encoder, DenseImages(sets["probe_train"])),
        features_and_labels(module.encoder, probe_test),
        steps=int(spec.probe.steps),
        max_train_pixels=int(spec.probe.max_train_pixels),
        seed=int(cfg.seed),
    )
    metrics = {
        "name": str(spec.name),
        "steps": trainer.global_step,
        "seconds": seconds,
        "learning_curve": curve.points,
        "probe": probe,
        "sets": {name: {**asdict(s), "fingerprint": s.fingerprint()} for name, s in specs.items()},
    }
    encoder_dir = run_dir / "encoder"
    encoder_dir.mkdir(exist_ok=True)
    state = {k: v.detach().contiguous() for k, v in module.encoder.state_dict().items()}
    save_file(state, encoder_dir / "model.safetensors", metadata=module.encoder.metadata())
    card = zoo.write_card(
        encoder_dir,
        {
            "name": str(cfg.ship or spec.name),
            "description": "The tiny image encoder of the embedded world, pretrained by beacon's Stage 0 "
            "(docs/foundation.md); loaded by model/image_branch=timm.",
            "built_by": {"command": "python -m beacon.pretrain " + " ".join(sys.argv[1:]), "commit": commit},
            "architecture": module.encoder.metadata(),
            "data": metrics["sets"],
            "metrics": {"probe": probe, "learning_curve": curve.points, "steps": trainer.global_step},
        },
    )
    metrics["card"] = {"files": card["files"]}
    temporary = run_dir / ".metrics.json.tmp"  # written last and atomically: its presence means the run is done
    temporary.write_text(json.dumps(metrics, indent=1) + "\n")
    temporary.replace(run_dir / "metrics.json")
    if cfg.ship:
        ship(encoder_dir, str(cfg.ship))
    print(f"pretrain {spec.name}: {trainer.global_step} steps in {seconds:.0f} s — {run_dir}")
    print(json.dumps(probe, indent=1))
    return metrics


@hydra.main(config_path=str(CONFIG_DIR), config_name="pretrain", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()

"""``python -m beacon.pretrain [pretrain=image_encoder|vlm] [ship=NAME] [overrides]``: Stage 0, the tiny foundation.

``pretrain=image_encoder`` trains the image encoder on dense labels of renders (:mod:`beacon.foundation.image_encoder`)
with a learning curve on the benchmark's val houses, then scores it with a linear probe; ``pretrain=vlm`` trains
the tiny VLM on grounded questions (:mod:`beacon.foundation.vlm`) and scores its answers on val houses. The sets are
rendered once into ``paths.data_dir/pretrain/``. The run folder (``runs/<date>/<time>-pretrain-<name>-s<seed>``, or
``hydra.run.dir``) receives ``config.yaml``, ``pretrain/`` (Lightning checkpoints, the logger's files), the export
(``encoder/``: ``model.safetensors`` with the architecture in its metadata; ``vlm/``: a transformers -hf InternVL
folder; each with ``card.json`` and ``README.md``) and ``metrics.json``. ``ship=NAME`` copies the export into
``src/beacon/zoo/NAME/`` (``image_branch=timm`` takes ``weights: NAME``, ``vlm=internvl_hf`` takes
``pretrained_path: NAME``). A run whose ``metrics.json`` exists is skipped; ``ckpt_path=last`` resumes from
``pretrain/checkpoints/last.ckpt``.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf
from safetensors.torch import save_file
from torch.utils.data import DataLoader, Dataset

from beacon import zoo
from beacon.config import CONFIG_DIR
from beacon.data.sampler import ResumableShuffle
from beacon.foundation import grounded_views
from beacon.foundation.curve import Curve
from beacon.foundation.grounded_qa import question_set
from beacon.foundation.image_encoder import (
    DenseImages,
    ImageEncoderPretraining,
    LearningCurve,
    features_and_labels,
    linear_probe,
)
from beacon.foundation.render_set import SetSpec, load_or_render
from beacon.foundation.vlm import Conversations, QACurve, VLMPretraining, collate, majority
from beacon.lit.resume import AtomicCheckpointIO, TrainingPosition
from beacon.provenance import git_commit


def _spec(node: DictConfig) -> SetSpec:
    return SetSpec(**OmegaConf.to_container(node, resolve=True))


def ship(export_dir: Path, name: str, zoo_dir: Path = zoo.ZOO_DIR) -> Path:
    """Copy a run's exported folder (``encoder/``, ``vlm/``) into the zoo as ``name``, its card renamed. The new
    folder is complete before it replaces a previous one (a crash leaves the old folder or the new one, never half of
    either)."""
    target, staging, old = zoo_dir / name, zoo_dir / f".{name}.staging", zoo_dir / f".{name}.old"
    for leftover in (staging, old):
        shutil.rmtree(leftover, ignore_errors=True)
    shutil.copytree(export_dir, staging)
    card = {k: v for k, v in json.loads((staging / zoo.CARD).read_text()).items() if k != "files"}
    zoo.write_card(staging, {**card, "name": name, "shipped_from_run": export_dir.parent.name})
    if target.exists():
        target.rename(old)
    staging.rename(target)
    shutil.rmtree(old, ignore_errors=True)
    print(f"shipped {target}")
    return target


@dataclass
class Task:
    """What one kind of pretraining brings to :func:`run`: its sets, module, training data and learning curve, and
    ``finish(export_dir)``, which measures the trained module, writes it into ``export_dir`` and returns its
    metrics and its card's architecture."""

    sets: dict[str, SetSpec]
    module: L.LightningModule
    dataset: Dataset
    curve: Curve
    finish: Callable[[Path], tuple[dict[str, Any], dict[str, Any]]]
    export_name: str
    description: str
    collate: Callable | None = None


def _refuse_overlap(train: SetSpec, other: SetSpec, what: str) -> None:
    seen = range(train.first_scene, train.first_scene + train.scenes)
    if (
        other.split == train.split
        and other.seed == train.seed
        and set(seen) & set(range(other.first_scene, other.first_scene + other.scenes))
    ):
        raise ValueError(
            f"{what}'s scenes {other.first_scene}..{other.first_scene + other.scenes - 1} overlap the "
            f"pretraining scenes {seen.start}..{seen.stop - 1} of split {train.split!r}: it must see houses "
            "the model never saw"
        )


def image_encoder_task(cfg: DictConfig, cache: Path) -> Task:
    """The image encoder on dense labels, its learning curve and linear probe on the benchmark's val houses."""
    spec = cfg.pretrain
    specs = {
        "train": _spec(spec.train_set),
        "probe_train": _spec(spec.probe.train_set),
        "probe_test": _spec(spec.probe.test_set),
    }
    _refuse_overlap(specs["train"], specs["probe_train"], "the probe (pretrain.probe.train_set)")
    sets = {name: load_or_render(s, cache, int(cfg.workers)) for name, s in specs.items()}
    train = DenseImages(sets["train"], flip=True)
    module = ImageEncoderPretraining(OmegaConf.to_container(spec.encoder, resolve=True), _optim(cfg))
    if float(spec.loss.category_balance):
        module.category_weights = train.category_weights(module.encoder.stride, float(spec.loss.category_balance))
    probe_test = DenseImages(sets["probe_test"])  # the learning curve's set and the probe's test set

    def finish(export_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
        probe = linear_probe(
            features_and_labels(module.encoder, DenseImages(sets["probe_train"])),
            features_and_labels(module.encoder, probe_test),
            steps=int(spec.probe.steps),
            max_train_pixels=int(spec.probe.max_train_pixels),
            seed=int(cfg.seed),
        )
        state = {k: v.detach().contiguous() for k, v in module.encoder.state_dict().items()}
        save_file(state, export_dir / "model.safetensors", metadata=module.encoder.metadata())
        return {"probe": probe}, module.encoder.metadata()

    return Task(
        specs,
        module,
        train,
        LearningCurve(probe_test, int(spec.curve_every_n_steps)),
        finish,
        "encoder",
        "The tiny image encoder of the embedded world, pretrained by beacon's Stage 0 (docs/foundation.md); "
        "loaded by model/image_branch=timm.",
    )


def vlm_task(cfg: DictConfig, cache: Path) -> Task:
    """The tiny VLM on grounded questions, its learning curve and final scores on the benchmark's val houses."""
    spec = cfg.pretrain
    specs = {"train": _spec(spec.train_set), "test": _spec(spec.test_set)}
    _refuse_overlap(specs["train"], specs["test"], "the test set (pretrain.test_set)")
    views = {name: grounded_views.load_or_render(s, cache, int(cfg.workers)) for name, s in specs.items()}
    share = float(spec.caption_share)
    train_qa = question_set(views["train"], int(spec.turns), int(cfg.seed), share)
    test_sets = question_set(views["test"], int(spec.test_turns), int(cfg.seed) + 1, share)
    test_qa = [qa for turns in test_sets for qa in turns]
    module = VLMPretraining(
        OmegaConf.to_container(spec.vlm, resolve=True),
        _optim(cfg),
        float(spec.dense_weight),
        float(spec.dense_none_weight),
        float(spec.grounding_weight),
    )
    if spec.init_from:
        module.load_hf(_model_folder(str(spec.init_from)))

    def finish(export_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
        scores = {
            "exact_match": module.exact_match(views["test"], test_qa),
            "pointing": module.pointing(views["test"], test_qa),
            "piece_attention": module.piece_attention(views["test"], test_qa),
            "majority_answer": majority(test_qa),
            "test_questions": len(test_qa),
        }
        module.save_hf(export_dir)
        return scores, {k: str(v) for k, v in OmegaConf.to_container(spec.vlm, resolve=True).items()}

    return Task(
        specs,
        module,
        Conversations(views["train"], train_qa),
        QACurve(views["test"], test_qa, int(spec.curve_every_n_steps)),
        finish,
        "vlm",
        "The tiny VLM of the embedded world (InternVL architecture, transformers -hf folder), pretrained by beacon's "
        "Stage 0 on grounded questions (docs/foundation.md); loaded by model/vlm=internvl_hf.",
        collate,
    )


TASKS = {"image_encoder": image_encoder_task, "vlm": vlm_task}


def _model_folder(name: str) -> Path:
    """A shipped foundation's folder (its files checked against its card) or a local folder."""
    folder = zoo.verified_folder(name) if zoo.is_entry(name) else Path(name).expanduser()
    if not (folder / "config.json").is_file():
        raise FileNotFoundError(
            f"pretrain.init_from={name!r} is neither a shipped foundation nor a folder with a config.json"
        )
    return folder


def _optim(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg.pretrain.optim, resolve=True)


def run(cfg: DictConfig, run_dir: Path) -> dict[str, Any] | None:
    """Pretrain into ``run_dir``, measure, export the model (and ship it with ``cfg.ship``); None when done already."""
    spec = cfg.pretrain
    if spec.kind not in TASKS:
        raise ValueError(f"pretrain.kind must be one of {sorted(TASKS)}, got {spec.kind!r}")
    if (run_dir / "metrics.json").is_file():
        print(f"{run_dir}: metrics.json exists, skipping (delete it to re-run)")
        if cfg.ship:
            ship(run_dir / json.loads((run_dir / "metrics.json").read_text()).get("export", "encoder"), str(cfg.ship))
        return None
    commit = git_commit()  # the source as this process found it, before anything ran
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    L.seed_everything(int(cfg.seed), workers=True)
    task = TASKS[spec.kind](cfg, Path(str(cfg.paths.data_dir)) / "pretrain")
    optim = _optim(cfg)
    sampler = ResumableShuffle(len(task.dataset), int(cfg.seed))
    loader = DataLoader(
        task.dataset, batch_size=int(optim["batch_size"]), sampler=sampler, drop_last=True, collate_fn=task.collate
    )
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
            task.curve,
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
    trainer.fit(task.module, train_dataloaders=loader, ckpt_path=resume, weights_only=True)
    trainer.save_checkpoint(last, weights_only=False)
    seconds = time.perf_counter() - started

    export_dir = run_dir / task.export_name
    export_dir.mkdir(exist_ok=True)
    scores, architecture = task.finish(export_dir)
    metrics = {
        "name": str(spec.name),
        "kind": str(spec.kind),
        "steps": trainer.global_step,
        "seconds": seconds,
        "learning_curve": task.curve.points,
        **scores,
        "sets": {name: {**asdict(s), "fingerprint": s.fingerprint()} for name, s in task.sets.items()},
        "export": task.export_name,
    }
    card = zoo.write_card(
        export_dir,
        {
            "name": str(cfg.ship or spec.name),
            "description": task.description,
            "built_by": {"command": "python -m beacon.pretrain " + " ".join(sys.argv[1:]), "commit": commit},
            "architecture": architecture,
            "data": metrics["sets"],
            "metrics": {**scores, "learning_curve": task.curve.points, "steps": trainer.global_step},
        },
    )
    metrics["card"] = {"files": card["files"]}
    temporary = run_dir / ".metrics.json.tmp"  # written last and atomically: its presence means the run is done
    temporary.write_text(json.dumps(metrics, indent=1) + "\n")
    temporary.replace(run_dir / "metrics.json")
    if cfg.ship:
        ship(export_dir, str(cfg.ship))
    print(f"pretrain {spec.name}: {trainer.global_step} steps in {seconds:.0f} s — {run_dir}")
    print(json.dumps(scores, indent=1))
    return metrics


@hydra.main(config_path=str(CONFIG_DIR), config_name="pretrain", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()

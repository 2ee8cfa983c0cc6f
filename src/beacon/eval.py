"""``python -m beacon.eval ckpt=PATH [split=val] [out=DIR] [data.root=DIR]``: evaluate a Stage-2 checkpoint;
``python -m beacon.eval baseline=NAME`` scores a baseline (:mod:`beacon.baselines.scoring`, conf/baseline/) the same
way.

The model is rebuilt from the config saved in the checkpoint (:mod:`beacon.lit.checkpoint`: nothing in it is
unpickled as code) and evaluated on the data its run was trained on (``data.root`` of the run's ``config.yaml``),
unless ``data=NAME`` or ``data.root=DIR`` is given; the dataset's grid must match the checkpoint's. Writes the same
files as the end of training (``metrics.json``, ``eval/``) into ``out``, else ``hydra.run.dir`` when given, else
``eval_<split>/`` in the checkpoint's run folder (a baseline: ``<paths.runs_dir>/baselines/<name>/``); in a ``-m``
sweep (``-m ckpt=A,B``) each job writes its sweep folder ``multirun/<date>/<time>/<job>/``. Evaluating twice gives
identical metrics. A Hydra app of ``paths``, ``data`` and ``baseline`` (conf/eval.yaml).
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from beacon.cli import checkpoint_data_root, output_dir
from beacon.config import command
from beacon.data.store import SplitDataset, open_split
from beacon.lit.checkpoint import stage2_and_split
from beacon.lit.stages import Stage2Module
from beacon.metrics.evaluation import evaluate, provenance, table
from beacon.provenance import git_commit
from beacon.safe_load import UnsafeCheckpointError
from beacon.viz.cases import draw_cases, model_heatmap


def model_and_split(checkpoint: Path, root, split: str, program: str) -> tuple[Stage2Module, SplitDataset]:
    """:func:`beacon.lit.checkpoint.stage2_and_split`, a bad checkpoint or data built on another grid ending
    ``program`` with a one-line message."""
    try:
        return stage2_and_split(checkpoint, root, split)
    except (UnsafeCheckpointError, FileNotFoundError, ValueError) as error:
        raise SystemExit(f"{program}: {error}") from None


USAGE = (
    "usage: python -m beacon.eval ckpt=PATH [split=val] [out=DIR] [data.root=DIR]\n"
    "       python -m beacon.eval baseline=NAME [baseline.path=FILE] [baseline.seed=0] [split=val] [out=DIR]\n"
    "(--help lists the options and the baselines)"
)


def _foundation_pointer(settings: dict, samples: list[dict], grid, out: Path) -> tuple:
    """The pretrained tiny VLM as a zero-shot pointing model (beacon.foundation.pointer); its answers are written
    to ``out/answers.jsonl`` (a JSONL that ``baseline=jsonl`` scores the same)."""
    from beacon.baselines.scoring import from_predictor
    from beacon.foundation.pointer import FoundationPointer

    pointer = FoundationPointer(str(settings["path"]))
    pred, extra = from_predictor(pointer, samples, grid, str(settings["mode"]))
    out.mkdir(parents=True, exist_ok=True)
    answers = zip(samples, pointer.answers, strict=True)
    lines = [json.dumps({"sample_id": sample["sample_id"], "answer": answer}) for sample, answer in answers]
    (out / "answers.jsonl").write_text("\n".join(lines) + "\n")
    extra["baseline"] |= {"name": "foundation_vlm", "path": str(settings["path"])}
    return pred, extra


def evaluate_baseline(cfg: DictConfig) -> None:
    """``baseline=NAME``: score a reference predictor or a JSONL of external predictions like any model."""
    from beacon.baselines.scoring import predictions
    from beacon.geometry import BEVGrid
    from beacon.metrics.evaluation import points_result, write_evaluation

    name = cfg.baseline.name
    settings = {key: value for key, value in cfg.baseline.items() if key != "name"}  # what this baseline takes
    dataset = open_split(cfg.data.root, cfg.split)
    grid = BEVGrid(dataset.grid["extent_m"], dataset.grid["cell_m"])
    samples = [dataset[i] for i in range(len(dataset))]
    train = open_split(cfg.data.root, "train").records() if name == "straight_ahead" else []
    out = output_dir(cfg.out, Path(str(cfg.paths.runs_dir)) / "baselines" / name)
    try:
        if name == "foundation_vlm":
            pred, extra = _foundation_pointer(settings, samples, grid, out)
        else:
            pred, extra = predictions(name, samples, grid, train, settings)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"beacon.eval: {error}") from None
    info = {
        **provenance({"baseline": name, **settings}, Path(str(cfg.data.root)), commit=git_commit()),
        "baseline": name,
        "baseline_seed": int(settings.get("seed", 0)),
    }
    result = points_result(samples, pred)
    metrics = write_evaluation(result, dataset, out, info, extra=extra)
    draw_cases(dataset, result, out / "eval" / "viz")
    print(f"baseline {name} on {cfg.split} — {out}\n{table(metrics)}")
    for key in ("missing", "unparsable", "unreadable_lines", "unknown_sample_ids", "no_valid_floor_point"):
        if extra["baseline"].get(key):
            print(f"{key}: {extra['baseline'][key]}")


@command("eval")
def main(cfg: DictConfig) -> None:
    if cfg.get("baseline"):
        evaluate_baseline(cfg)
        return
    if not cfg.ckpt:
        raise SystemExit(USAGE)
    checkpoint = Path(cfg.ckpt)
    root = checkpoint_data_root(cfg, checkpoint, "beacon.eval")
    module, dataset = model_and_split(checkpoint, root, cfg.split, "beacon.eval")
    out = output_dir(cfg.out, checkpoint.resolve().parents[2] / f"eval_{cfg.split}")
    info = provenance(module.hparams["model_config"], root, checkpoint, commit=git_commit())
    metrics, result = evaluate(module.model, dataset, out, info)
    draw_cases(dataset, result, out / "eval" / "viz", model_heatmap(module.model))
    print(f"{checkpoint} on {cfg.split} of {root} — {out}\n{table(metrics)}")


if __name__ == "__main__":
    main()

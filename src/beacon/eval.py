"""``python -m beacon.eval ckpt=PATH [split=val] [out=DIR] [data.root=DIR]``: evaluate a Stage-2 checkpoint;
``python -m beacon.eval baseline=NAME`` scores a baseline (:mod:`beacon.baselines.scoring`) the same way.

The model is rebuilt from the config saved in the checkpoint (:mod:`beacon.lit.checkpoint`: nothing in it is
unpickled as code). The dataset's grid must match the checkpoint's. Writes the same files as the end of training
(``metrics.json``, ``eval/``) into ``out`` (default: ``eval_<split>/`` beside the checkpoint's run folder);
evaluating twice gives identical metrics.
"""

from __future__ import annotations

import sys
from pathlib import Path

from beacon.data.store import SplitDataset, open_split
from beacon.lit.checkpoint import stage2_and_split
from beacon.lit.stages import Stage2Module
from beacon.metrics.evaluation import evaluate, provenance, table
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
    "       python -m beacon.eval baseline=NAME [baseline.path=FILE] [baseline.seed=0] [split=val] [out=DIR]"
)


def evaluate_baseline(cfg, options: dict[str, str]) -> None:
    """``baseline=NAME``: score a reference predictor or a JSONL of external predictions like any model."""
    from beacon.baselines.scoring import NAMES, predictions
    from beacon.geometry import BEVGrid
    from beacon.metrics.evaluation import points_result, write_evaluation

    name = options["baseline"]
    if name not in NAMES:
        raise SystemExit(f"beacon.eval: unknown baseline {name!r}; available: {', '.join(NAMES)}")
    dataset = open_split(cfg.data.root, options["split"])
    grid = BEVGrid(dataset.grid["extent_m"], dataset.grid["cell_m"])
    samples = [dataset[i] for i in range(len(dataset))]
    train = open_split(cfg.data.root, "train").records() if name == "straight_ahead" else []
    settings = {"path": options["baseline.path"], "seed": options["baseline.seed"]}
    try:
        pred, extra = predictions(name, samples, grid, train, settings)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"beacon.eval: {error}") from None
    out = Path(options["out"]) if options["out"] else Path(str(cfg.paths.runs_dir)) / "baselines" / name
    info = {
        **provenance({"baseline": name, **settings}, Path(str(cfg.data.root))),
        "baseline": name,
        "baseline_seed": int(settings["seed"]),
    }
    result = points_result(samples, pred)
    metrics = write_evaluation(result, dataset, out, info, extra=extra)
    draw_cases(dataset, result, out / "eval" / "viz")
    print(f"baseline {name} on {options['split']} — {out}\n{table(metrics)}")
    for key in ("missing", "unparsable", "unreadable_lines", "unknown_sample_ids", "no_valid_floor_point"):
        if extra["baseline"].get(key):
            print(f"{key}: {extra['baseline'][key]}")


def main(argv: list[str] | None = None) -> None:
    from beacon.cli import parse

    defaults = {"ckpt": "", "split": "val", "out": "", "baseline": "", "baseline.path": "", "baseline.seed": "0"}
    cfg, options = parse(list(sys.argv[1:] if argv is None else argv), defaults)
    if options["baseline"]:
        evaluate_baseline(cfg, options)
        return
    if not options["ckpt"]:
        raise SystemExit(USAGE)
    checkpoint = Path(options["ckpt"])
    module, dataset = model_and_split(checkpoint, cfg.data.root, options["split"], "beacon.eval")
    out = Path(options["out"]) if options["out"] else checkpoint.resolve().parents[2] / f"eval_{options['split']}"
    info = provenance(module.hparams["model_config"], Path(str(cfg.data.root)), checkpoint)
    metrics, result = evaluate(module.model, dataset, out, info)
    draw_cases(dataset, result, out / "eval" / "viz", model_heatmap(module.model))
    print(f"{checkpoint} on {options['split']} — {out}\n{table(metrics)}")


if __name__ == "__main__":
    main()

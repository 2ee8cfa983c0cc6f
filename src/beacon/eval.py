"""``python -m beacon.eval ckpt=PATH [split=val] [out=DIR] [data.root=DIR]``: evaluate a Stage-2 checkpoint;
``python -m beacon.eval baseline=NAME`` scores a baseline (:mod:`beacon.baselines.scoring`) the same way.

The model is rebuilt from the config saved in the checkpoint (not from today's defaults) and the checkpoint is read
with ``torch.load(weights_only=True)`` (:mod:`beacon.safe_load`) — nothing in it is unpickled as code, and a file
that tries is refused. The dataset's grid must match the
checkpoint's. Writes the same files as the end of training (``metrics.json``, ``eval/``) into ``out`` (default:
``eval_<split>/`` beside the checkpoint's run folder); evaluating twice gives identical metrics.
"""

from __future__ import annotations

import sys
from pathlib import Path

from beacon.data.store import open_split
from beacon.evaluate import evaluate, provenance, table
from beacon.lit.stages import Stage2Module
from beacon.safe_load import UnsafeCheckpointError, load_checkpoint


def load_stage2(checkpoint: str | Path) -> Stage2Module:
    """A Stage-2 module rebuilt from its checkpoint's saved config, with its weights."""
    state = load_checkpoint(checkpoint)
    if "hyper_parameters" not in state or "model_config" not in state["hyper_parameters"]:
        raise ValueError(f"{checkpoint} is not a beacon Stage-2 Lightning checkpoint (no saved model config)")
    module = Stage2Module(**state["hyper_parameters"])
    module.load_state_dict(state["state_dict"])
    return module.eval()


def model_and_split(checkpoint: Path, root, split: str, program: str) -> tuple[Stage2Module, object]:
    """The checkpoint's Stage-2 module and the split to evaluate it on; a bad checkpoint, or data built on another
    grid, ends ``program`` with a one-line message."""
    try:
        module = load_stage2(checkpoint)
    except (UnsafeCheckpointError, FileNotFoundError, ValueError) as error:
        raise SystemExit(f"{program}: {error}") from None
    dataset = open_split(root, split)
    saved = (module.grid.extent_m, module.grid.cell_m)
    if (float(dataset.grid["extent_m"]), float(dataset.grid["cell_m"])) != saved:
        raise SystemExit(
            f"{program}: the dataset at {root} uses grid {dataset.grid}, the checkpoint {saved}: "
            "use data built with the checkpoint's grid"
        )
    return module, dataset


USAGE = (
    "usage: python -m beacon.eval ckpt=PATH [split=val] [out=DIR] [data.root=DIR]\n"
    "       python -m beacon.eval baseline=NAME [baseline.path=FILE] [baseline.seed=0] [split=val] [out=DIR]"
)


def evaluate_baseline(cfg, options: dict[str, str]) -> None:
    """``baseline=NAME``: score a reference predictor or a JSONL of external predictions like any model."""
    from beacon.baselines.scoring import NAMES, predictions
    from beacon.evaluate import points_result, write_evaluation
    from beacon.geometry import BEVGrid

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
    metrics = write_evaluation(points_result(samples, pred), dataset, out, info, extra=extra)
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
    metrics = evaluate(module.model, dataset, out, info)
    print(f"{checkpoint} on {options['split']} — {out}\n{table(metrics)}")


if __name__ == "__main__":
    main()

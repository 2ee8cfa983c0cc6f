"""Data-loader benchmark: train batches per second from the built dataset against the Stage-2 step time.

``BeaconDataModule(cfg.data.root)`` on the train split (shuffled by its ResumableShuffle, collated into the batch
of docs/geometry.md) at the default config's Stage-2 batch size and ``data.loader.num_workers``; the first batch
(worker start-up included) is reported apart, the rest as the mean over ``--batches``. The Stage-2 step (forward +
backward + AdamW, tiny preset ``experiment=full``) is measured in the same run by ``train_step.stage2`` unless
``--step-seconds`` gives it. The loader keeps up when its seconds per batch are below the step's. Nothing is built:
without a dataset the script says so and exits.

    python experiments/benchmarks/loader.py                         # prints markdown
    python experiments/benchmarks/loader.py --write docs/benchmarks.md
    python experiments/benchmarks/loader.py --quick                 # 5 batches, 1 step repeat
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchmark_report import compose, machine_description, write_section

from beacon.data.datamodule import BeaconDataModule
from beacon.data.store import MANIFEST


def loader_seconds(root: str, batch_size: int, workers: int, batches: int) -> tuple[float, float]:
    """(seconds to the first batch, mean seconds per batch over the next ``batches``)."""
    data = BeaconDataModule(root, batch_size=batch_size, num_workers=workers, build_if_missing=False)
    data.setup()
    start = time.perf_counter()
    iterator = iter(data.train_dataloader())
    next(iterator)
    first = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(batches):
        next(iterator)
    return first, (time.perf_counter() - start) / batches


def markdown(rows: list[dict], batch_size: int, batches: int, step_s: float, step_source: str) -> str:
    lines = [
        "### Data loader (`experiments/benchmarks/loader.py`)",
        "",
        f"Train split, batch size {batch_size} (the default Stage-2 batch), mean over {batches} batches after the "
        f"first; Stage-2 step (tiny preset, forward + backward + AdamW) {step_s:.3f} s ({step_source}). The loader "
        "keeps up when s / batch < s / step.",
        "",
        "| workers | first batch (s) | s / batch | batches / s | s / step | keeps up |",
        "|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['workers']} | {r['first']:.2f} | {r['per_batch']:.3f} | {1 / r['per_batch']:.1f} | {step_s:.3f} | "
            f"{'yes' if r['per_batch'] < step_s else 'no'} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, nargs="+", help="loader worker counts (default: data.loader's)")
    parser.add_argument("--batches", type=int, default=50)
    parser.add_argument("--step-seconds", type=float, help="Stage-2 step time; default: measured here")
    parser.add_argument("--repeats", type=int, default=3, help="Stage-2 steps timed when measuring it")
    parser.add_argument("--quick", action="store_true", help="5 batches, 1 step repeat")
    parser.add_argument("--write", help="markdown file whose loader section is replaced with the results")
    args = parser.parse_args()
    batches, repeats = (5, 1) if args.quick else (args.batches, args.repeats)
    cfg = compose(["experiment=full"])
    root, batch_size = str(cfg.data.root), int(cfg.optim.stage2.batch_size)
    if not (Path(root) / MANIFEST).is_file():
        print(f"loader.py: no dataset at {root} (no {MANIFEST}); build it with `python -m beacon.data.build` first")
        return
    workers = args.workers or [int(cfg.data.loader.num_workers)]
    rows = []
    for w in workers:
        first, per_batch = loader_seconds(root, batch_size, w, batches)
        rows.append(dict(workers=w, first=first, per_batch=per_batch))
        print(f"done workers={w}", flush=True)
    if args.step_seconds is None:
        from train_step import stage2

        step_s, source = stage2("full", batch_size, 1, repeats)["step_s"], f"median of {repeats}, measured here"
    else:
        step_s, source = args.step_seconds, "given by --step-seconds"
    table = markdown(rows, batch_size, batches, step_s, source)
    print(table)
    if args.write:
        write_section(args.write, "loader", machine_description() + "\n\n" + table)
        print(f"wrote the loader section of {args.write}")


if __name__ == "__main__":
    main()

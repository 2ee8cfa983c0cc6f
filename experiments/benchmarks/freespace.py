"""Free-space cue benchmark: counting each image column once (the shipped path for level rigs) against walking
every ray (the reference, kept for pitched rigs), on real rendered views of the embedded dataset.

    python experiments/benchmarks/freespace.py                      # batch 8, strides 1 and 2
    python experiments/benchmarks/freespace.py --write docs/benchmarks.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmark_report import compose, machine_description, median_seconds, write_section

from beacon.data.datamodule import collate
from beacon.data.store import MANIFEST, open_split
from beacon.geometry import BEVGrid, freespace_from_depth


def run(batch_size: int, strides: list[int], repeats: int) -> list[dict]:
    cfg = compose(["experiment=full"])
    if not (Path(cfg.data.root) / MANIFEST).is_file():
        raise SystemExit(f"freespace.py: no dataset at {cfg.data.root}; build it with `python -m beacon.data.build`")
    split = open_split(cfg.data.root, "val")
    batch = collate([split[i] for i in range(batch_size)])
    grid = BEVGrid(float(cfg.data.grid.extent_m), float(cfg.data.grid.cell_m))
    rows = []
    for stride in strides:
        inputs = (batch["depth"], batch["intrinsics"], batch["cam_to_agent"], grid)
        cues = {m: freespace_from_depth(*inputs, pixel_stride=stride, method=m) for m in ("rays", "columns")}
        seconds = {
            f"{m}_s": median_seconds(
                lambda m=m, inputs=inputs, stride=stride: freespace_from_depth(*inputs, pixel_stride=stride, method=m),
                repeats,
            )
            for m in cues
        }
        rays = int(batch["depth"][..., ::stride, ::stride].gt(0).sum())
        difference = float((cues["rays"] - cues["columns"]).abs().max())
        rows.append({"stride": stride, "rays": rays, **seconds, "max_diff": difference})
    return rows


def markdown(rows: list[dict], batch_size: int, repeats: int) -> str:
    lines = [
        "### Free-space cue (`experiments/benchmarks/freespace.py`)",
        "",
        f"A batch of {batch_size} val samples (4 views of 112², G = 64); median of {repeats} calls after a warm-up. "
        "Reference: every ray walked at half-cell steps (`method='rays'`); shipped: each image column walked once "
        "and every ray's range of its samples summed by a difference array (`method='columns'`, chosen "
        "automatically for level cameras). `ratio` = shipped time ÷ reference time; `max diff` = the largest "
        "difference between the two cues.",
        "",
        "| pixel stride | rays | reference ms | shipped ms | ratio | max diff |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['stride']} | {r['rays']} | {1e3 * r['rays_s']:.1f} | {1e3 * r['columns_s']:.1f} | "
            f"{r['columns_s'] / r['rays_s']:.3f} | {r['max_diff']:.1e} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--strides", type=int, nargs="+", default=[2, 1], help="2 is the BEV encoder's default")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", help="markdown file whose freespace section is replaced with the results")
    args = parser.parse_args()
    rows = run(args.batch, args.strides, args.repeats)
    table = markdown(rows, args.batch, args.repeats)
    print(table)
    if args.write:
        write_section(args.write, "freespace", machine_description() + "\n\n" + table)
        print(f"wrote the freespace section of {args.write}")


if __name__ == "__main__":
    main()

"""BEV pooling benchmark: beacon's backends against the Lift-Splat "cumsum trick", with memcpy bandwidth.

Every backend pools N points with C channels onto the paper's 128×128 grid (sum, plus mean and max for the
beacon backends), starting from agent-frame xy so the cell computation is timed too. The reference is the
cumsum trick of Lift-Splat-Shoot / BEVFusion's CPU path (sort by cell, cumulative sum, difference at cell
boundaries), written here. Bandwidth counts bytes read plus bytes written; memcpy is measured in the same run
on a tensor as large as the features.

    python experiments/benchmarks/bev_pool.py                       # full table, prints markdown
    python experiments/benchmarks/bev_pool.py --write docs/benchmarks.md
    python experiments/benchmarks/bev_pool.py --points 1e5 --channels 64 --repeats 3   # quick
"""

from __future__ import annotations

import argparse
import statistics

import torch
from benchmark_report import machine_description, median_seconds, write_section

from beacon.geometry import BEVGrid, bev_pool, torch_scatter_available

GRID = BEVGrid(6.4, 0.1)


def cumsum_trick_pool(features: torch.Tensor, xy: torch.Tensor, grid: BEVGrid) -> torch.Tensor:
    """Reference sum pooling by the cumsum trick: (N, C), (N, 2) -> (1, C, G, G)."""
    flat, valid = grid.flat_index(xy)
    features, ranks = features[valid], flat[valid]
    order = ranks.argsort()
    features, ranks = features[order].cumsum(dim=0), ranks[order]
    last = torch.ones_like(ranks, dtype=torch.bool)
    last[:-1] = ranks[1:] != ranks[:-1]
    features, ranks = features[last], ranks[last]
    features = torch.cat([features[:1], features[1:] - features[:-1]])
    out = features.new_zeros(grid.size * grid.size, features.shape[1])
    out[ranks] = features
    return out.view(1, grid.size, grid.size, -1).permute(0, 3, 1, 2)


def run(points: list[int], channels: list[int], repeats: int) -> tuple[list[dict], float]:
    backends = ["torch"] + (["torch_scatter"] if torch_scatter_available() else [])
    rows = []
    memcpy_rates = []
    for n in points:
        for c in channels:
            generator = torch.Generator().manual_seed(0)
            xy = torch.rand(n, 2, generator=generator) * 2 * GRID.extent_m - GRID.extent_m
            features = torch.randn(n, c, generator=generator)
            scratch = torch.empty_like(features)
            feature_bytes = features.numel() * 4
            moved = feature_bytes + xy.numel() * 4 + GRID.size**2 * c * 4  # read features and xy, write grid
            memcpy = median_seconds(lambda f=features, s=scratch: s.copy_(f), repeats)
            memcpy_rates.append(2 * feature_bytes / memcpy / 1e9)

            reference = median_seconds(lambda f=features, p=xy: cumsum_trick_pool(f, p, GRID), repeats)
            expected = bev_pool(features, xy, GRID, "sum")
            error = float((cumsum_trick_pool(features, xy, GRID) - expected).abs().max())
            rows.append(
                dict(
                    n=n,
                    c=c,
                    name="cumsum trick (reference)",
                    reduce="sum",
                    seconds=reference,
                    ratio=1.0,
                    gbps=moved / reference / 1e9,
                    memcpy_gbps=memcpy_rates[-1],
                    error=error,
                )
            )
            for backend in backends:
                for reduce in ("sum", "mean", "max"):
                    seconds = median_seconds(
                        lambda f=features, p=xy, b=backend, r=reduce: bev_pool(f, p, GRID, r, backend=b), repeats
                    )
                    rows.append(
                        dict(
                            n=n,
                            c=c,
                            name=backend,
                            reduce=reduce,
                            seconds=seconds,
                            ratio=seconds / reference,
                            gbps=moved / seconds / 1e9,
                            memcpy_gbps=memcpy_rates[-1],
                            error=None,
                        )
                    )
            print(f"done N={n:.0e} C={c}", flush=True)
    return rows, statistics.median(memcpy_rates)


def markdown(rows: list[dict], repeats: int) -> str:
    lines = [
        "### BEV pooling (`experiments/benchmarks/bev_pool.py`)",
        "",
        f"Grid 128×128 (6.4 m @ 0.1 m), points uniform over the grid, median of {repeats} runs after a warm-up.",
        "`ratio` = time / time of the cumsum-trick reference for the same N and C (below 1 is faster).",
        "GB/s counts features and xy read plus the grid written; memcpy GB/s counts read plus write of a",
        "tensor as large as the features, measured in the same run. `max err` is the reference's largest",
        "deviation from the `torch` sum (the cumsum trick loses float32 precision on long prefix sums).",
        "",
        "| N | C | implementation | reduce | time (ms) | ratio to reference | GB/s | memcpy GB/s | max err |",
        "|---:|---:|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        error = f"{r['error']:.1e}" if r["error"] is not None else ""
        lines.append(
            f"| {r['n']:.0e} | {r['c']} | {r['name']} | {r['reduce']} | {r['seconds'] * 1e3:.1f} | "
            f"{r['ratio']:.2f} | {r['gbps']:.2f} | {r['memcpy_gbps']:.1f} | {error} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=float, nargs="+", default=[1e5, 1e6, 4e6])
    parser.add_argument("--channels", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", help="markdown file whose bev_pool section is replaced with the results")
    args = parser.parse_args()
    rows, _ = run([int(n) for n in args.points], args.channels, args.repeats)
    table = markdown(rows, args.repeats)
    print(table)
    if args.write:
        write_section(args.write, "bev_pool", machine_description() + "\n\n" + table)
        print(f"wrote the bev_pool section of {args.write}")


if __name__ == "__main__":
    main()

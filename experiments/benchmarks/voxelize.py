"""Voxelisation benchmark: beacon's ``voxelize`` (flat voxel keys, one ``unique``, a segment mean) against a naive
reference in the same run, with points/s and the share of memcpy bandwidth.

The reference is what one writes first: ``unique`` over the (b, k, i, j) coordinate rows (``dim=0``), then
``index_add_`` for the per-voxel counts and feature sums. Both produce the same occupied voxels, counts and mean
features (checked on every size). The points are uniform over the grid and the height range of the geometry
branch, in a batch of 8 clouds, as the depth of four views gives them.

Bandwidth counts the points and features read once; memcpy is measured in the same run on a tensor of that size.

    python experiments/benchmarks/voxelize.py
    python experiments/benchmarks/voxelize.py --points 1e5 --repeats 3
    python experiments/benchmarks/voxelize.py --write docs/benchmarks.md
"""

from __future__ import annotations

import argparse

import torch
from benchmark_report import machine_description, median_seconds, write_section

from beacon.geometry import BEVGrid, voxelize

GRID = BEVGrid(6.4, 0.2)
Z_MIN, Z_MAX, Z_BINS = -0.1, 2.3, 8
BATCH = 8


def naive_voxelize(points: torch.Tensor, features: torch.Tensor, batch_index: torch.Tensor):
    """Reference: (N, 3), (N, C), (N,) -> coords (M, 4) sorted, counts (M,), mean features (M, C)."""
    ij = GRID.xy_to_cell(points[:, :2])
    k = torch.floor((points[:, 2] - Z_MIN) / (Z_MAX - Z_MIN) * Z_BINS).long()
    valid = GRID.cell_in_bounds(ij) & (k >= 0) & (k < Z_BINS)
    rows = torch.stack([batch_index, k, ij[:, 0], ij[:, 1]], dim=1)[valid]
    coords, inverse = torch.unique(rows, dim=0, return_inverse=True)
    counts = torch.zeros(coords.shape[0], dtype=torch.long).index_add_(0, inverse, torch.ones_like(inverse))
    sums = features.new_zeros(coords.shape[0], features.shape[1]).index_add_(0, inverse, features[valid])
    return coords, counts, sums / counts[:, None]


def cloud(n: int, channels: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    xy = (torch.rand(n, 2, generator=generator) * 2 - 1) * GRID.extent_m
    z = Z_MIN + torch.rand(n, 1, generator=generator) * (Z_MAX - Z_MIN)
    features = torch.rand(n, channels, generator=generator)
    return torch.cat([xy, z], dim=1), features, torch.randint(0, BATCH, (n,), generator=generator)


def run(points: list[int], channels: int, repeats: int) -> list[dict]:
    rows = []
    for n in points:
        xyz, features, batch_index = cloud(n, channels)
        read = (xyz.numel() + features.numel()) * 4 + batch_index.numel() * 8
        source = torch.empty(read // 4)
        scratch = torch.empty_like(source)
        memcpy_gbps = 2 * read / median_seconds(lambda s=source, d=scratch: d.copy_(s), repeats) / 1e9

        shipped = voxelize(xyz, GRID, Z_MIN, Z_MAX, Z_BINS, features, batch_index, BATCH)
        coords, counts, means = naive_voxelize(xyz, features, batch_index)
        same = (
            torch.equal(shipped.coords, coords)
            and torch.equal(shipped.counts, counts)
            and torch.allclose(shipped.features, means, atol=1e-6)
        )
        timed = {
            "naive unique(dim=0) + index_add (reference)": lambda p=xyz, f=features, b=batch_index: naive_voxelize(
                p, f, b
            ),
            "beacon voxelize": lambda p=xyz, f=features, b=batch_index: voxelize(
                p, GRID, Z_MIN, Z_MAX, Z_BINS, f, b, BATCH
            ),
        }
        reference = None
        for name, fn in timed.items():
            seconds = median_seconds(fn, repeats)
            reference = reference or seconds
            rows.append(
                dict(
                    n=n,
                    name=name,
                    seconds=seconds,
                    ratio=seconds / reference,
                    points_per_s=n / seconds,
                    memcpy_share=read / seconds / 1e9 / memcpy_gbps,
                    voxels=int(counts.shape[0]),
                    same=same,
                )
            )
        print(f"done N={n:.0e}", flush=True)
    return rows


def markdown(rows: list[dict], channels: int, repeats: int) -> str:
    lines = [
        "### Voxelisation (`experiments/benchmarks/voxelize.py`)",
        "",
        f"Batch of {BATCH} clouds, points uniform over the {GRID.size}×{GRID.size} grid ({GRID.extent_m} m @ "
        f"{GRID.cell_m} m) and {Z_BINS} height bins over [{Z_MIN}, {Z_MAX}) m, {channels} feature channel(s) "
        f"(the geometry branch's within-bin height), median of {repeats} runs after a warm-up. `ratio` = time / "
        "the reference's time for the same N (below 1 is faster); `% memcpy` = the rate of reading the points and "
        "features once, as a share of memcpy's rate measured in the same run; `same` = identical voxels and counts, "
        "means within 1e-6.",
        "",
        "| N | implementation | time (ms) | ratio to reference | Mpoints/s | % memcpy | voxels | same |",
        "|---:|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n']:,} | {r['name']} | {r['seconds'] * 1e3:.1f} | {r['ratio']:.2f} | "
            f"{r['points_per_s'] / 1e6:.1f} | {100 * r['memcpy_share']:.1f} | {r['voxels']} | "
            f"{'yes' if r['same'] else 'NO'} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=float, nargs="+", default=[1e5, 4e5, 1.6e6])
    parser.add_argument("--channels", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", help="markdown file whose voxelize section is replaced with the results")
    args = parser.parse_args()
    rows = run([int(n) for n in args.points], args.channels, args.repeats)
    table = markdown(rows, args.channels, args.repeats)
    print(table)
    if args.write:
        write_section(args.write, "voxelize", machine_description() + "\n\n" + table)
        print(f"wrote the voxelize section of {args.write}")


if __name__ == "__main__":
    main()

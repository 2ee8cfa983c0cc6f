"""Geodesic benchmark: batched distance fields of ``beacon.geometry.geodesic_distance`` against scipy's Dijkstra.

K random maps (K, G, G) with about 70 % traversable cells (seeded), one traversable source cell per map, one
distance field (G, G) per map in metres. The reference builds the same graph independently — 8-connected moves
between traversable cells, ``cell_m`` orthogonally and ``cell_m·√2`` diagonally, a diagonal only where both
orthogonal cells it passes are traversable (no corner cutting), as ``beacon/geometry/geodesic.py`` defines it —
and runs ``scipy.sparse.csgraph.dijkstra`` once per map. Both are timed in the same run, graph building included.
beacon itself calls scipy's Dijkstra once per map too, so the ratio shows its graph building and batching.

    python experiments/benchmarks/geodesic.py                       # G = 64 and 128, K = 64, prints markdown
    python experiments/benchmarks/geodesic.py --write docs/benchmarks.md
    python experiments/benchmarks/geodesic.py --quick               # K = 8, 1 repeat
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from benchmark_report import machine_description, median_seconds, write_section
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from beacon.geometry import geodesic_distance

CELL_M = 0.1
FREE_FRACTION = 0.7


def reference_field(free: np.ndarray, source: np.ndarray, cell_m: float) -> np.ndarray:
    """scipy Dijkstra on the directed 8-neighbour graph of one map. (G, G) bool, (2,) -> (G, G) float64 metres."""
    g = free.shape[0]
    padded = np.pad(free, 1)
    index = np.pad(np.arange(g * g).reshape(g, g), 1, constant_values=-1)
    rows, cols, weights = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            ok = free & padded[1 + di : 1 + di + g, 1 + dj : 1 + dj + g]
            if di and dj:  # no corner cutting: both orthogonal cells must be free
                ok &= padded[1 + di : 1 + di + g, 1 : 1 + g] & padded[1 : 1 + g, 1 + dj : 1 + dj + g]
            rows.append(index[1:-1, 1:-1][ok])
            cols.append(index[1 + di : 1 + di + g, 1 + dj : 1 + dj + g][ok])
            weights.append(np.full(int(ok.sum()), cell_m * (math.sqrt(2.0) if di and dj else 1.0)))
    graph = csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(g * g, g * g))
    field = dijkstra(graph, directed=True, indices=int(source[0] * g + source[1])).reshape(g, g)
    field[~free] = np.inf
    return field


def random_maps(k: int, g: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(K, G, G) bool maps with about FREE_FRACTION free cells and (K, 2) free source cells."""
    rng = np.random.default_rng(seed)
    maps = rng.random((k, g, g)) < FREE_FRACTION
    sources = np.stack([(free := np.argwhere(m))[rng.integers(len(free))] for m in maps])
    return maps, sources


def run(sizes: list[int], k: int, repeats: int) -> list[dict]:
    """Per G: ms per field of beacon and of the reference on the same K maps, and how far they differ."""
    rows = []
    for g in sizes:
        maps, sources = random_maps(k, g)
        beacon_s = median_seconds(lambda m=maps, s=sources: geodesic_distance(m, s, CELL_M), repeats)
        scipy_s = median_seconds(
            lambda m=maps, s=sources: [reference_field(a, b, CELL_M) for a, b in zip(m, s, strict=True)], repeats
        )
        ours = geodesic_distance(maps, sources, CELL_M).double().numpy()
        reference = np.stack([reference_field(a, b, CELL_M) for a, b in zip(maps, sources, strict=True)])
        reachable = np.isfinite(reference)
        rows.append(
            dict(
                g=g,
                beacon_ms=beacon_s / k * 1e3,
                scipy_ms=scipy_s / k * 1e3,
                same_reachable=bool((np.isfinite(ours) == reachable).all()),
                max_diff=float(np.abs(ours[reachable] - reference[reachable]).max()),
                reachable=float(reachable.sum() / maps.sum()),
            )
        )
        print(f"done G={g}", flush=True)
    return rows


def markdown(rows: list[dict], k: int, repeats: int) -> str:
    lines = [
        "### Geodesic distance fields (`experiments/benchmarks/geodesic.py`)",
        "",
        f"{k} random G×G maps ({FREE_FRACTION:.0%} free cells, seeded) at {CELL_M} m cells, one source per map; "
        f"median of {repeats} runs after a warm-up, divided by {k}. Reference: scipy's Dijkstra on an independently "
        "built 8-connected graph (√2 diagonals, no corner cutting), one call per map (beacon also calls scipy's "
        "Dijkstra once per map: the ratio shows its own graph building and batching). `ratio` = beacon time ÷ "
        "reference time (below 1 is faster; within ±10 % neither is named faster). `max abs diff` over the "
        "reachable cells (beacon returns float32); `same reachable` = both give inf at the same cells; `reachable` "
        "= share of free cells the source reaches.",
        "",
        "| G | beacon ms / field | scipy reference ms / field | ratio | faster | max abs diff (m) | same reachable "
        "| reachable |",
        "|---:|---:|---:|---:|---|---:|---|---:|",
    ]
    for r in rows:
        ratio = r["beacon_ms"] / r["scipy_ms"]
        faster = "neither (±10 %)" if 0.9 < ratio < 1.1 else "beacon" if ratio < 1 else "reference"
        lines.append(
            f"| {r['g']} | {r['beacon_ms']:.2f} | {r['scipy_ms']:.2f} | {ratio:.2f} | {faster} | {r['max_diff']:.1e} | "
            f"{'yes' if r['same_reachable'] else 'NO'} | {r['reachable']:.0%} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--maps", type=int, default=64, help="K, the number of maps (one source each)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="K = 8, 1 repeat")
    parser.add_argument("--write", help="markdown file whose geodesic section is replaced with the results")
    args = parser.parse_args()
    k, repeats = (8, 1) if args.quick else (args.maps, args.repeats)
    table = markdown(run(args.sizes, k, repeats), k, repeats)
    print(table)
    if args.write:
        write_section(args.write, "geodesic", machine_description() + "\n\n" + table)
        print(f"wrote the geodesic section of {args.write}")


if __name__ == "__main__":
    main()

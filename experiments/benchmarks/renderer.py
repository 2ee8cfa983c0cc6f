"""Procedural renderer benchmark: 4-view RGB-D samples per second, the shipped tiled renderer against the reference.

The shipped default (``tile=14``: each view split into 14-pixel tiles, each tile traced against the primitives in
its frustum only, all tiles in a few batched passes) against the reference ``tile=None`` (every ray against every
primitive in one vectorised pass), measured in the same run on one scene and one free pose. A sample is one
``Renderer.render`` call: rgb (4, S, S, 3) uint8, depth (4, S, S) float32. One more row renders the data build's
window of a traversability estimate: 9 poses at 24², shipped as one ``render_many`` call, the reference one call
per pose. The images of both are compared exactly.

    python experiments/benchmarks/renderer.py                       # 112² and 448², prints markdown
    python experiments/benchmarks/renderer.py --write docs/benchmarks.md
    python experiments/benchmarks/renderer.py --quick               # 112² and 224², 1 repeat
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from benchmark_report import machine_description, median_seconds, write_section

from beacon.sim.procedural.renderer import Renderer, RigSpec
from beacon.sim.procedural.scene import generate_scene
from beacon.sim.protocol import Pose

SHIPPED_TILE = 14
SCENE_SEED, TIMESTEP = 4, 2
WINDOW_SIZE, WINDOW_SHOTS = 24, 9  # the default build's window image side and a typical window's poses


def free_pose(scene) -> Pose:
    """A traversable pose inside the scene (as the renderer's equality test picks it)."""
    free = np.argwhere(scene.world_grid(0.1))
    xy = (free[len(free) // 3] + 0.5) * 0.1
    return Pose(float(xy[0]), float(xy[1]), 0.7)


def run(sizes: list[int], repeats: int) -> list[dict]:
    """Per image side S: samples/s of the shipped and the reference renderer, and whether their images match."""
    scene = generate_scene(SCENE_SEED)
    pose = free_pose(scene)
    rows = []
    for size in sizes:
        renderers = {
            name: Renderer(scene, RigSpec(size=size), tile=tile)
            for name, tile in (("shipped", SHIPPED_TILE), ("reference", None))
        }
        seconds = {name: median_seconds(lambda r=r: r.render(pose, TIMESTEP), repeats) for name, r in renderers.items()}
        shipped, reference = (renderers[name].render(pose, TIMESTEP) for name in ("shipped", "reference"))
        identical = np.array_equal(shipped.rgb, reference.rgb) and np.array_equal(shipped.depth, reference.depth)
        rows.append(
            dict(
                image=f"{size}²",
                shipped=1 / seconds["shipped"],
                reference=1 / seconds["reference"],
                identical=identical,
            )
        )
        print(f"done {size}²", flush=True)
    shots = window_shots(scene)
    shipped, reference = Renderer(scene, tile=SHIPPED_TILE), Renderer(scene, tile=None)
    seconds = {
        "shipped": median_seconds(lambda: shipped.render_many(shots, WINDOW_SIZE), repeats),
        "reference": median_seconds(lambda: [reference.render(p, t, WINDOW_SIZE) for p, t in shots], repeats),
    }
    together = shipped.render_many(shots, WINDOW_SIZE)
    alone = [reference.render(p, t, WINDOW_SIZE) for p, t in shots]
    identical = all(
        np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth) for a, b in zip(together, alone, strict=True)
    )
    rows.append(
        dict(
            image=f"{WINDOW_SHOTS} × {WINDOW_SIZE}² (window)",
            shipped=WINDOW_SHOTS / seconds["shipped"],
            reference=WINDOW_SHOTS / seconds["reference"],
            identical=identical,
        )
    )
    return rows


def window_shots(scene) -> list[tuple[Pose, int]]:
    """Free poses spread over the scene at two timesteps, as an estimate's window of poses near its targets."""
    free = np.argwhere(scene.world_grid(0.1))
    cells = [free[(k * len(free)) // WINDOW_SHOTS] for k in range(WINDOW_SHOTS)]
    return [(Pose(*((cell + 0.5) * 0.1).tolist(), 0.7 * k), TIMESTEP + k % 2) for k, cell in enumerate(cells)]


def markdown(rows: list[dict], repeats: int) -> str:
    lines = [
        "### Procedural renderer (`experiments/benchmarks/renderer.py`)",
        "",
        f"Scene seed {SCENE_SEED}, one free pose, timestep {TIMESTEP} (the window: {WINDOW_SHOTS} free poses at two "
        "timesteps); one sample = 4 views of RGB-D; median of "
        f"{repeats} renders after a warm-up. Shipped: `tile={SHIPPED_TILE}` (frustum-culled tiles); reference: "
        "`tile=None` (every ray against every primitive). `ratio` = shipped samples/s ÷ reference samples/s (above 1 "
        "is faster); `identical` = `np.array_equal` on rgb and on depth. One torch thread, as each data-build "
        "worker runs.",
        "",
        "| image | shipped samples/s | reference samples/s | ratio | identical |",
        "|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['image']} | {r['shipped']:.2f} | {r['reference']:.2f} | {r['shipped'] / r['reference']:.2f} | "
            f"{'yes' if r['identical'] else 'NO'} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[112, 448])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="112² and 224², 1 repeat")
    parser.add_argument("--write", help="markdown file whose renderer section is replaced with the results")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the data build runs 1 per worker)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    sizes, repeats = ([112, 224], 1) if args.quick else (args.sizes, args.repeats)
    table = markdown(run(sizes, repeats), repeats)
    print(table)
    if args.write:
        write_section(args.write, "renderer", machine_description() + "\n\n" + table)
        print(f"wrote the renderer section of {args.write}")


if __name__ == "__main__":
    main()

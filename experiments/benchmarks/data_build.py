"""Data-build benchmark: the default dataset's per-scene work, this checkout against a reference commit, same run.

Each side builds the same scenes' store items (``beacon.data.builder.build_scene``: simulate, draw instructions,
render, construct the supervision, encode) in its own process on one thread, as one build worker does, alternating
sides for ``--repeats`` rounds. The reference is the source tree of ``--reference`` (a git worktree made for the run,
removed after). Both sides must produce byte-identical items (a hash over every item), so the build's content and
checksums are unchanged. Also printed: where the time goes on this checkout (cProfile, cumulative seconds of the
build's parts) and the whole build's projected time (per-scene time × the default's 240 scenes ÷ 2 workers).

    python experiments/benchmarks/data_build.py                     # reference 9e8433a (before the speed-ups)
    python experiments/benchmarks/data_build.py --write docs/benchmarks.md
    python experiments/benchmarks/data_build.py --quick             # 2 scenes, 1 round
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmark_report import REPO_ROOT, machine_description, write_section

REFERENCE = "9e8433a"  # the data build before this benchmark's speed-ups (issue 22)
SCENES = ("train-0005", "train-0017", "train-0042", "train-0100", "train-0150", "val-0003", "val-0021")
PARTS = {  # cProfile function names -> the part of the build they are
    "render_many": "render (main views and the estimate's window)",
    "_instructions": "instructions (targets, snapping, reachability)",
    "world_grid": "scene's free-space grid",
    "generate_scene": "scene generation",
    "traversability_estimate": "traversability estimate (after its renders)",
    "region_mask": "geodesic supervision regions",
    "encode_item": "encoding the store item",
}

CHILD = r"""
import cProfile, hashlib, json, pickle, pstats, sys, time
import torch
import beacon
torch.set_num_threads(1)
from beacon.config import compose
from beacon.data.builder import build_scene, data_config_dict, scene_quotas
cfg = compose([])
content = data_config_dict(cfg.data)
scenes, profile = json.loads(sys.argv[1]), sys.argv[2] == "1"
quota = {"train": cfg.data.train_size // cfg.data.train_scenes, "val": cfg.data.val_size // cfg.data.val_scenes}
digest, items = hashlib.sha256(), 0
profiler = cProfile.Profile() if profile else None
start = time.perf_counter()
if profiler: profiler.enable()
for scene in scenes:
    for item in build_scene((scene, quota[scene.split("-")[0]]), content):
        digest.update(pickle.dumps(item)); items += 1
if profiler: profiler.disable()
seconds = time.perf_counter() - start
parts = {}
if profiler:
    stats = pstats.Stats(profiler).stats
    for (file, line, name), (_, _, _, cumulative, _) in stats.items():
        if "beacon" in file:
            parts[name] = max(parts.get(name, 0.0), cumulative)
result = {"seconds": seconds, "items": items, "hash": digest.hexdigest(), "parts": parts}
print(json.dumps({**result, "package": beacon.__file__}))
"""


def measure(source: Path, scenes: list[str], profile: bool = False) -> dict:
    """Build ``scenes`` with the beacon package under ``source``/src in a fresh one-thread process."""
    env = {**os.environ, "PYTHONPATH": str(source / "src"), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(scenes), "1" if profile else "0"],
        env=env,
        cwd=source,
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(result["package"]).resolve().is_relative_to(source.resolve()):
        raise RuntimeError(f"the child imported beacon from {result['package']}, not from {source}")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=REFERENCE)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--write", type=Path)
    args = parser.parse_args()
    scenes = list(SCENES[:2] if args.quick else SCENES)
    repeats = 1 if args.quick else args.repeats

    with tempfile.TemporaryDirectory() as folder:
        reference = Path(folder) / "reference"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(reference), args.reference],
            cwd=REPO_ROOT,
            check=True,
            capture_output=True,
        )
        try:
            times: dict[str, list[float]] = {"reference": [], "this checkout": []}
            hashes: dict[str, set[str]] = {"reference": set(), "this checkout": set()}
            for _ in range(repeats):
                for side, source in (("reference", reference), ("this checkout", REPO_ROOT)):
                    result = measure(source, scenes)
                    times[side].append(result["seconds"])
                    hashes[side].add(result["hash"])
                    items = result["items"]
            profiled = measure(REPO_ROOT, scenes, profile=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(reference)], cwd=REPO_ROOT, check=False)

    identical = len(hashes["reference"] | hashes["this checkout"]) == 1
    ref, new = (statistics.median(times[side]) for side in ("reference", "this checkout"))
    per_scene = {side: statistics.median(t) / len(scenes) for side, t in times.items()}
    lines = [
        "## Data build (per-scene work, one worker)",
        "",
        machine_description(),
        f"{len(scenes)} scenes of the default dataset ({items} store items), median of {repeats} alternating rounds; "
        f"reference `{args.reference}`. `python experiments/benchmarks/data_build.py`.",
        "",
        "| path | seconds for the scenes | per scene | default build projected (240 scenes ÷ 2 workers) |",
        "|---|---:|---:|---:|",
    ]
    for side, seconds in (("reference", ref), ("this checkout", new)):
        lines.append(f"| {side} | {seconds:.2f} | {per_scene[side]:.2f} | {per_scene[side] * 240 / 2 / 60:.1f} min |")
    lines += [
        "",
        f"Speed-up {ref / new:.2f}×; items byte-identical on both sides: **{'yes' if identical else 'NO'}**.",
        "",
        "Where this checkout's time goes (cProfile, cumulative, one profiled round; a part that calls another "
        "includes it):",
        "",
        "| part | seconds | share |",
        "|---|---:|---:|",
    ]
    total = profiled["seconds"]
    for name, label in PARTS.items():
        seconds = profiled["parts"].get(name, 0.0)
        lines.append(f"| {label} | {seconds:.2f} | {seconds / total:.0%} |")
    lines.append(f"| all (profiled) | {total:.2f} | 100% |")
    body = "\n".join(lines)
    print(body)
    if args.write:
        write_section(args.write, "data_build", body)
    if not identical:
        sys.exit("the two sides built different items")


if __name__ == "__main__":
    main()

"""Scaling benchmark: time and peak memory of one Stage-2 forward + backward against BEV grid size, depth points and
views, with a fitted growth exponent per axis and a log-log plot of each into ``docs/images/scaling_<axis>.png``.

The tiny preset (``experiment=full``, random weights, ``Stage2Module`` as in training) on a synthetic batch in the
docs/geometry.md layout — no dataset. One axis varies at a time around G = 64, 112² images, 4 views: the grid through
``data.grid.cell_m`` = 2·6.4 m / G (the grid spans ±``extent_m``), the depth points through ``data.image_size``
(the VLM is rebuilt for it), the views by feeding the first V of the four views to the BEV encoder (the VLM's
prompt has exactly four view slots, so it always sees all four). Peak memory: the peak resident set size of the
process during one step minus the resident size just before it (Linux ``VmHWM``, reset through
``/proc/self/clear_refs``; the free heap trimmed first), in the same process as the timing. Every point is measured
twice: per sample (every sample its own observation, the reference) and shared (``--group`` instructions of each
observation, the views encoded once per observation as ``data.loader.observation_group`` batches them) — and a
third time shared with the decoder on a twice-coarser working grid (``model.fusion.work_stride=2``), the new path.

    python experiments/benchmarks/scaling.py                        # full sweep, prints markdown, writes plots
    python experiments/benchmarks/scaling.py --write docs/benchmarks.md
    python experiments/benchmarks/scaling.py --quick --images /tmp  # G in {32, 64} only, 1 repeat
"""

from __future__ import annotations

import argparse
import ctypes
import gc
from pathlib import Path

import numpy as np
import torch
from benchmark_report import REPO_ROOT, compose, machine_description, median_seconds, write_section
from omegaconf import OmegaConf

from beacon.geometry import BEVGrid, rig
from beacon.lit.stages import Stage2Module

EXTENT_M = 6.4
BASE = {"grid": 64, "image": 112, "views": 4}
AXES = {"grid": [32, 64, 128, 256], "image": [56, 112, 224], "views": [1, 2, 4]}
QUICK_AXES = {"grid": [32, 64], "image": [112], "views": [4]}
PATHS = ("", "shared_", "coarse_")  # the column prefixes of the three measured paths
X_LABEL = {"grid": "G (cells per side)", "image": "depth points per sample (V·H·W)", "views": "views V"}


def build_model(grid_size: int, image_size: int, work_stride: int = 1) -> torch.nn.Module:
    """The tiny preset's Stage-2 model on a G×G grid for image_size² views, its decoder at ``work_stride``, in
    train mode."""
    cfg = compose(
        [
            "experiment=full",
            f"data.grid.cell_m={2 * EXTENT_M / grid_size}",
            f"data.image_size={image_size}",
            f"model.fusion.work_stride={work_stride}",
        ]
    )
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    assert BEVGrid(grid["extent_m"], grid["cell_m"]).size == grid_size
    return Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2)).model.train()


def synthetic_batch(batch: int, size: int, grid_size: int) -> dict:
    """rgb uint8 (B, 4, 3, S, S), depth (B, 4, S, S) a flat floor, rig intrinsics (B, 4, 3, 3) and cam_to_agent
    (B, 4, 4, 4), region_mask / traversable bool (B, G, G), target_xy (B, 2), B instructions."""
    generator = torch.Generator().manual_seed(0)
    intrinsics, cam_to_agent = rig(4, size=(size, size))
    down = (torch.arange(size) + 0.5 - size / 2) / (size / 2)
    floor = torch.where(down > 0, 1.25 / down.clamp_min(1e-6), torch.zeros_like(down))
    cells = torch.arange(grid_size) - grid_size / 2
    region = (cells[:, None] - grid_size / 4) ** 2 + cells[None] ** 2 < (grid_size / 8) ** 2
    return {
        "rgb": torch.randint(0, 256, (batch, 4, 3, size, size), dtype=torch.uint8, generator=generator),
        "depth": floor.view(1, 1, size, 1).expand(batch, 4, size, size).contiguous(),
        "intrinsics": intrinsics.float().expand(batch, 4, 3, 3),
        "cam_to_agent": cam_to_agent.float().expand(batch, 4, 4, 4),
        "region_mask": region.expand(batch, grid_size, grid_size),
        "traversable": torch.ones(batch, grid_size, grid_size, dtype=torch.bool),
        "target_xy": torch.tensor([[EXTENT_M / 2, 0.0]]).expand(batch, 2),
        "instruction": ["go behind the red sofa"] * batch,
    }


def step(model: torch.nn.Module, batch: dict, views: int, group: int) -> None:
    """One forward + backward with each run of ``group`` samples one observation (1: every sample its own); the BEV
    encoder sees the first ``views`` views of each observation once, the VLM all four."""
    model.zero_grad(set_to_none=True)
    first = {k: batch[k][::group, :views] for k in ("rgb", "depth", "intrinsics", "cam_to_agent")}
    bev = model.bev_encoder(first["rgb"], first["depth"], first["intrinsics"], first["cam_to_agent"])
    size = batch["rgb"].shape[0]
    views_of = (torch.arange(size) // group) * group  # every sample shows its observation's first sample's views
    grouped = {**batch, "observation": views_of, **{k: batch[k][views_of] for k in first}}
    model.loss(model(grouped, bev=bev.repeat_interleave(group, dim=0)).head, batch).backward()


def _status_kib(field: str) -> int:
    line = next(x for x in Path("/proc/self/status").read_text().splitlines() if x.startswith(field + ":"))
    return int(line.split()[1])


def peak_mib(model: torch.nn.Module, fn) -> float:
    """Peak resident memory of one (warmed-up) call of ``fn`` above the resident memory before it, with ``model``'s
    gradients freed first so that they count, MiB (Linux)."""
    model.zero_grad(set_to_none=True)
    gc.collect()
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    Path("/proc/self/clear_refs").write_text("5")  # reset VmHWM to the current VmRSS
    before = _status_kib("VmRSS")
    fn()
    return (_status_kib("VmHWM") - before) / 1024


def run(axes: dict[str, list[int]], batch_size: int, group: int, repeats: int) -> list[dict]:
    """One row per (axis, value): the point's G, image size, views, x (the axis quantity), seconds and MiB per sample,
    shared, and shared at work_stride 2 (``coarse_``)."""
    points = [(axis, {**BASE, axis: value}) for axis, values in axes.items() for value in values]
    results, built, model, coarse_model = {}, None, None, None
    for _, p in sorted(points, key=lambda point: (point[1]["grid"], point[1]["image"])):
        key = (p["grid"], p["image"], p["views"])
        if key in results:
            continue
        if built != key[:2]:  # one model per grid and image size, points sorted so each is built once
            built, model = key[:2], build_model(p["grid"], p["image"])
            coarse_model = build_model(p["grid"], p["image"], work_stride=2)
        batch = synthetic_batch(batch_size, p["image"], p["grid"])
        per_sample = lambda m=model, b=batch, v=p["views"]: step(m, b, v, 1)  # noqa: E731
        shared = lambda m=model, b=batch, v=p["views"]: step(m, b, v, group)  # noqa: E731
        coarse = lambda m=coarse_model, b=batch, v=p["views"]: step(m, b, v, group)  # noqa: E731
        results[key] = dict(
            seconds=median_seconds(per_sample, repeats),
            mib=peak_mib(model, per_sample),
            shared_seconds=median_seconds(shared, repeats),
            shared_mib=peak_mib(model, shared),
            coarse_seconds=median_seconds(coarse, repeats),
            coarse_mib=peak_mib(coarse_model, coarse),
        )
        print(f"done G={key[0]} image={key[1]} views={key[2]}", flush=True)
    rows = []
    for axis, p in points:
        x = {"grid": p["grid"], "image": p["views"] * p["image"] ** 2, "views": p["views"]}[axis]
        rows.append(dict(axis=axis, x=x, **p, **results[(p["grid"], p["image"], p["views"])]))
    return rows


def exponent(rows: list[dict], key: str) -> float | None:
    """Least-squares slope of log(key) against log(x); None with fewer than two points."""
    if len(rows) < 2:
        return None
    return float(np.polyfit(np.log([r["x"] for r in rows]), np.log([max(r[key], 1e-9) for r in rows]), 1)[0])


def growth(slope: float | None) -> str:
    if slope is None:
        return "— (one point)"
    names = {0: "constant", 1: "linear", 2: "quadratic", 3: "cubic"}
    nearest = round(slope)
    return f"{slope:.2f} (≈ {names[nearest]})" if nearest in names and abs(slope - nearest) <= 0.25 else f"{slope:.2f}"


def plot(rows: list[dict], axis: str, folder: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["x"] for r in rows]
    figure, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, key, label in ((left, "seconds", "s / forward + backward"), (right, "mib", "peak memory (MiB)")):
        ax.loglog(x, [r[key] for r in rows], "o-", label=f"per sample (slope {growth(exponent(rows, key))})")
        for variant, style, name in (("shared", "s--", "shared"), ("coarse", "^:", "shared, work_stride 2")):
            column = f"{variant}_{key}"
            ax.loglog(x, [r[column] for r in rows], style, label=f"{name} (slope {growth(exponent(rows, column))})")
        ax.set_xlabel(X_LABEL[axis])
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    path = folder / f"scaling_{axis}.png"
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def markdown(rows: list[dict], batch_size: int, group: int, repeats: int, plots: list[Path]) -> str:
    lines = [
        "### Scaling of a Stage-2 step (`experiments/benchmarks/scaling.py`)",
        "",
        f"Tiny preset, random weights, synthetic batch of {batch_size}; one forward + backward (no optimiser step), "
        f"median of {repeats} after a warm-up. Base point G = {BASE['grid']}, {BASE['image']}² images, "
        f"{BASE['views']} views; one axis varies at a time (views: the BEV encoder's input only; the VLM always "
        "sees the four). Peak memory = peak resident set size during one step minus the resident size before it "
        "(Linux VmHWM reset through /proc/self/clear_refs), same process. `per sample`: every sample its own "
        f"observation (the reference); `shared`: {group} instructions of each observation, the views encoded once; "
        "`coarse`: shared, with the decoder on a twice-coarser working grid (`model.fusion.work_stride=2`); "
        "`ratio` = that path's time / the per-sample time.",
        "",
        "| axis | G | image | views | depth points / sample | s / step per sample | s / step shared | ratio | "
        "s / step coarse | ratio | peak MiB per sample | peak MiB shared | peak MiB coarse |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['axis']} | {r['grid']} | {r['image']}² | {r['views']} | {r['views'] * r['image'] ** 2} | "
            f"{r['seconds']:.3f} | {r['shared_seconds']:.3f} | {r['shared_seconds'] / r['seconds']:.2f} | "
            f"{r['coarse_seconds']:.3f} | {r['coarse_seconds'] / r['seconds']:.2f} | "
            f"{r['mib']:.0f} | {r['shared_mib']:.0f} | {r['coarse_mib']:.0f} |"
        )
    lines += [
        "",
        "| axis | against | time exponent per sample | shared | coarse | memory exponent per sample | shared | "
        "coarse |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for axis in dict.fromkeys(r["axis"] for r in rows):
        selected = [r for r in rows if r["axis"] == axis]
        lines.append(
            f"| {axis} | {X_LABEL[axis]} | "
            + " | ".join(growth(exponent(selected, f"{path}{k}")) for k in ("seconds", "mib") for path in PATHS)
            + " |"
        )
    if plots:
        shown = [p.resolve().relative_to(REPO_ROOT) if p.resolve().is_relative_to(REPO_ROOT) else p for p in plots]
        lines += ["", "Plots: " + ", ".join(f"`{p}`" for p in shown) + "."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch-size", type=int, help="default: the tiny preset's Stage-2 batch size")
    parser.add_argument("--group", type=int, default=4, help="instructions per observation of the shared path")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--images", default=str(REPO_ROOT / "docs" / "images"), help="folder for the scaling_<axis>.png plots"
    )
    parser.add_argument("--quick", action="store_true", help="G in {32, 64}, 112² and 4 views only, 1 repeat")
    parser.add_argument("--write", help="markdown file whose scaling section is replaced with the results")
    args = parser.parse_args()
    axes, repeats = (QUICK_AXES, 1) if args.quick else (AXES, args.repeats)
    batch_size = args.batch_size or int(compose(["experiment=full"]).optim.stage2.batch_size)
    torch.manual_seed(0)
    if batch_size % args.group:
        raise SystemExit(f"scaling.py: batch {batch_size} is not a multiple of --group {args.group}")
    rows = run(axes, batch_size, args.group, repeats)
    folder = Path(args.images)
    folder.mkdir(parents=True, exist_ok=True)
    plots = [plot(rows_, axis, folder) for axis in axes if len(rows_ := [r for r in rows if r["axis"] == axis]) > 1]
    table = markdown(rows, batch_size, args.group, repeats, plots)
    print(table)
    if args.write:
        write_section(args.write, "scaling", machine_description() + "\n\n" + table)
        print(f"wrote the scaling section of {args.write}")


if __name__ == "__main__":
    main()

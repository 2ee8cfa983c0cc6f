"""Predictor benchmark: ``beacon.Predictor.predict`` latency on CPU, one sample and batched.

The tiny preset (``experiment=full``) with random weights, wrapped as ``Predictor(Stage2Module(...))`` — the
checkpoint path builds the same module. Inputs are synthetic, in the Predictor's layout: rgb uint8 (V, H, W, 3)
random, depth (V, H, W) a flat floor seen by the rig's cameras, ``beacon.geometry.rig`` intrinsics (V, 3, 3) and
cam_to_agent (V, 4, 4); a batch stacks B of them with B instructions. The time includes input checks, the model
and the peak search (top-3 modes); medians after one warm-up call.

    python experiments/benchmarks/predictor.py                      # batch 1 and 8, prints markdown
    python experiments/benchmarks/predictor.py --write docs/benchmarks.md
    python experiments/benchmarks/predictor.py --quick              # 2 repeats
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from benchmark_report import compose, machine_description, median_seconds, write_section
from omegaconf import OmegaConf

from beacon import Predictor
from beacon.geometry import rig
from beacon.lit.stages import Stage2Module

INSTRUCTION = "go behind the red sofa"


def make_predictor() -> tuple[Predictor, int, int]:
    """The tiny preset with random weights; returns it with its view count and image size."""
    cfg = compose(["experiment=full"])
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    torch.manual_seed(0)
    module = Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2))
    return Predictor(module), int(cfg.data.num_views), int(cfg.data.image_size)


def inputs(batch: int, views: int, size: int) -> tuple[np.ndarray, ...]:
    """rgb (B, V, S, S, 3) uint8, depth (B, V, S, S), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4)."""
    intrinsics, cam_to_agent = (t.float().numpy() for t in rig(views, size=(size, size)))
    down = (np.arange(size) + 0.5 - size / 2) / (size / 2)  # tangent below the optical axis
    floor = np.where(down > 0, 1.25 / np.maximum(down, 1e-6), 0.0).astype(np.float32)
    rgb = np.random.default_rng(0).integers(0, 256, (batch, views, size, size, 3), dtype=np.uint8)
    depth = np.tile(floor[:, None], (batch, views, 1, size))
    return rgb, depth, *(np.repeat(t[None], batch, axis=0) for t in (intrinsics, cam_to_agent))


def run(batch_sizes: list[int], repeats: int) -> tuple[list[dict], dict]:
    predictor, views, size = make_predictor()
    rows = []
    for b in batch_sizes:
        arrays = inputs(b, views, size)
        if b == 1:  # the single-sample call: no leading B, one str
            seconds = median_seconds(lambda a=arrays: predictor.predict(*(x[0] for x in a), INSTRUCTION), repeats)
        else:
            seconds = median_seconds(lambda a=arrays, b=b: predictor.predict(*a, [INSTRUCTION] * b), repeats)
        rows.append(dict(batch=b, call_ms=seconds * 1e3, sample_ms=seconds / b * 1e3))
        print(f"done batch {b}", flush=True)
    parameters = sum(p.numel() for p in predictor.model.parameters())
    return rows, dict(views=views, size=size, grid=predictor.grid.size, parameters=parameters)


def markdown(rows: list[dict], setup: dict, repeats: int) -> str:
    lines = [
        "### Predictor latency (`experiments/benchmarks/predictor.py`)",
        "",
        f"Tiny preset (`experiment=full`, {setup['parameters'] / 1e6:.1f} M parameters, random weights), "
        f"{setup['views']} views of {setup['size']}², BEV {setup['grid']}×{setup['grid']}, CPU; median of "
        f"{repeats} `predict` calls after a warm-up (input checks, model, top-3 modes). Batch 1 is the single-sample "
        "call (no leading B, one instruction).",
        "",
        "| batch | ms / call | ms / sample | samples / s |",
        "|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['batch']} | {r['call_ms']:.1f} | {r['sample_ms']:.1f} | {1e3 / r['sample_ms']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--quick", action="store_true", help="2 repeats")
    parser.add_argument("--write", help="markdown file whose predictor section is replaced with the results")
    args = parser.parse_args()
    repeats = 2 if args.quick else args.repeats
    rows, setup = run(args.batch_sizes, repeats)
    table = markdown(rows, setup, repeats)
    print(table)
    if args.write:
        write_section(args.write, "predictor", machine_description() + "\n\n" + table)
        print(f"wrote the predictor section of {args.write}")


if __name__ == "__main__":
    main()

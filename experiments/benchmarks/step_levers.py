"""Stage-2 step levers that leave the model as it is: channels-last 2-D convolutions, ``torch.compile`` on CPU and
bf16 autocast (what ``trainer.precision=bf16-mixed`` does), each against the eager float32 step in the same run
(issue 22 asks for them to be reported, winning or not); and ``whole_prompts``, the reference for the language
model's shared prefix: each prompt run whole through the language model, as every step did before the prompts of
an observation shared their prefix (docs/architecture.md), so its ratio above 1 is what the sharing saves. The
frozen image encoder's feature cache (``image_branch=timm``'s ``feature_cache_mb``) is off on every side but
``feature_cache_warm``, where every step after the first finds the batch's views cached: the step of a training
epoch after the first, when the cache holds the split's views.

``experiment=full`` (or ``--experiment``) at batch 16, four instructions of each of four observations
(``observation_group=4``), AdamW as in training. Each lever gets its own model built from the same seed; the sides
alternate for ``--rounds`` rounds of ``--steps`` optimiser steps after a warm-up, and the table gives each side's
median step and its ratio to the eager one. ``torch.compile`` wraps the heatmap head (the ConvFuser decoder: three
3×3 convolutions per instruction at G = 64, most of the step's time); its first step, which compiles, is timed
apart. Under bf16 autocast the SECOND 3D stack, the distributions over the cells and the losses stay float32 (the
model does that itself).

    python experiments/benchmarks/step_levers.py
    python experiments/benchmarks/step_levers.py --write docs/benchmarks.md
    python experiments/benchmarks/step_levers.py --experiment full_guess_image_foundation --levers bf16_autocast \
        --write docs/benchmarks.md   # its own section, step_levers_full_guess_image_foundation
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from benchmark_report import compose, machine_description, write_section
from omegaconf import OmegaConf
from train_step import _batch, without_feature_cache

from beacon.lit.stages import Stage2Module

LEVERS = ("eager", "channels_last", "compile_head", "bf16_autocast", "whole_prompts", "feature_cache_warm")


def build(lever: str, cfg, batch: dict):
    """A fresh model from seed 0 with ``lever`` applied -> (one optimiser step, seconds its first step took)."""
    torch.manual_seed(0)
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    model = Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2)).model.train()
    if lever != "feature_cache_warm":
        without_feature_cache(model)
    if lever == "channels_last":  # the 2-D convolutions' weights (the 3-D ones have no channels-last of rank 4)
        for conv in (m for m in model.modules() if isinstance(m, torch.nn.Conv2d)):
            conv.to(memory_format=torch.channels_last)
    elif lever == "compile_head":
        model.head = torch.compile(model.head)
    elif lever == "whole_prompts":  # the shared-prefix path replaced by the whole prompts' one
        model.vlm._shared_prefix_hidden = lambda embeddings, mask, *_shared: model.vlm._whole_prompts_hidden(
            embeddings, mask
        )
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)

    autocast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=lever == "bf16_autocast")

    def step() -> None:
        optimiser.zero_grad(set_to_none=True)
        with autocast:  # what trainer.precision=bf16-mixed does around the forward and the loss
            loss = model.loss(model(batch).head, batch)
        loss.backward()
        optimiser.step()

    start = time.perf_counter()
    step()
    return step, time.perf_counter() - start


def run(
    rounds: int, steps: int, levers: tuple[str, ...] = LEVERS, experiment: str = "full"
) -> dict[str, dict[str, float]]:
    cfg = compose([f"experiment={experiment}"])
    batch = _batch(cfg, 16, 4)
    built = {lever: build(lever, cfg, batch) for lever in levers}
    times: dict[str, list[float]] = {lever: [] for lever in levers}
    for _ in range(rounds):
        for lever, (step, _) in built.items():
            for _ in range(steps):
                start = time.perf_counter()
                step()
                times[lever].append(time.perf_counter() - start)
    return {lever: {"step_s": statistics.median(times[lever]), "first_s": built[lever][1]} for lever in levers}


def section_name(experiment: str) -> str:
    """The docs section a run writes: ``step_levers`` for ``full``, one of its own for any other experiment."""
    return "step_levers" if experiment == "full" else f"step_levers_{experiment}"


def markdown(results: dict[str, dict[str, float]], rounds: int, steps: int, note: str, experiment: str = "full") -> str:
    eager = results["eager"]["step_s"]
    title = "" if experiment == "full" else f" for `experiment={experiment}`"
    lines = [
        f"### Stage-2 step levers{title} (`experiments/benchmarks/step_levers.py`)",
        "",
        machine_description() + (f" {note}" if note else ""),
        "",
        f"`experiment={experiment}`, batch 16 as 4 observations × 4 instructions; median of {rounds} alternating "
        f"rounds × {steps} optimiser steps per side after its first step. `ratio` = s / step over the eager step's "
        "(below 1 is faster); `first step` includes `torch.compile`'s compilation.",
        "",
        "| lever | s / step | ratio | first step s |",
        "|---|---:|---:|---:|",
    ]
    for lever, r in results.items():
        lines.append(f"| {lever} | {r['step_s']:.3f} | {r['step_s'] / eager:.2f} | {r['first_s']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--experiment", default="full", help="the experiment whose Stage-2 step is measured")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--levers", nargs="+", choices=LEVERS[1:], default=LEVERS[1:], help="besides eager")
    parser.add_argument("--note", default="", help="said after the machine line (e.g. what else ran)")
    parser.add_argument("--write", help="markdown file whose section (section_name) is replaced")
    args = parser.parse_args()
    results = run(args.rounds, args.steps, ("eager", *args.levers), args.experiment)
    table = markdown(results, args.rounds, args.steps, args.note, args.experiment)
    print(table)
    if args.write:
        write_section(args.write, section_name(args.experiment), table)


if __name__ == "__main__":
    main()

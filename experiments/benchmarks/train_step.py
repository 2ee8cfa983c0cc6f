"""Train-step benchmark: seconds per Stage-1 and Stage-2 optimiser step, with the forward time of each component
(VLM, free-space cue, image branch, geometry branch, gate, fusion / head, loss) and peak memory.

One real batch from the embedded dataset's train split; AdamW as in training. Every row's model is built first;
after one warm-up step each, the rows take ``--repeats`` steps in turn for ``--rounds`` rounds (a machine whose
speed drifts slows every row alike), and each row's median step is reported. Each experiment is measured twice on
batches of the same size: ``group`` 1 — every sample its own observation, the per-sample path every batch took
before observations were shared (the reference) — and ``group`` k — k instructions of each of B / k observations,
as ``data.loader.observation_group=k`` draws them, the views encoded once per observation. Peak memory is the
process's peak resident set size (CPU).

    python experiments/benchmarks/train_step.py   # full at work_stride 1 (the reference), full (work_stride 2),
                                                    # the same 2x wider, full_foundation, full_xattn,
                                                    # vlm_point_head, full_guess_image_foundation
    python experiments/benchmarks/train_step.py --experiments full --rounds 2
    python experiments/benchmarks/train_step.py --write docs/benchmarks.md
    python experiments/benchmarks/train_step.py --experiments full@model.fusion.work_stride=1 full

An experiment written ``NAME@KEY=VALUE,…`` is NAME with those config overrides. Every row's ratio is against the
group-1 step of the first experiment listed with the same NAME (by default ``full@model.fusion.work_stride=1``, the
paper's decoder grid that every step was measured on before the tiny presets took ``work_stride`` 2, for ``full``'s
rows).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from collections import defaultdict
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import torch
from benchmark_report import compose, machine_description, write_section
from omegaconf import OmegaConf

import beacon.models.bev_encoder as encoder_module
from beacon.data.datamodule import collate
from beacon.data.store import MANIFEST, open_split
from beacon.lit.stages import Stage1Module, Stage2Module

COMPONENTS = ("vlm", "freespace", "image_branch", "geometry_branch", "gate", "head", "loss")


class ForwardTimer:
    """Wall time of each component's forward, summed over a step (hooks; the free-space cue by wrapping)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self._started: dict[str, float] = {}

    def attach(self, name: str, module: torch.nn.Module | None) -> None:
        if module is None:
            return
        module.register_forward_pre_hook(lambda *_: self._started.__setitem__(name, time.perf_counter()))
        module.register_forward_hook(lambda *_: self._add(name))

    def _add(self, name: str) -> None:
        self.seconds[name] += time.perf_counter() - self._started.pop(name)

    @contextmanager
    def freespace(self):
        original = encoder_module.freespace_from_depth

        def timed(*args, **kwargs):
            start = time.perf_counter()
            out = original(*args, **kwargs)
            self.seconds["freespace"] += time.perf_counter() - start
            return out

        encoder_module.freespace_from_depth = timed
        try:
            yield
        finally:
            encoder_module.freespace_from_depth = original


def _batch(cfg, batch_size: int, group: int) -> dict:
    """``group`` instructions of each of ``batch_size / group`` observations of the train split (the first ones that
    hold that many)."""
    if not (Path(cfg.data.root) / MANIFEST).is_file():
        raise SystemExit(f"train_step.py: no dataset at {cfg.data.root}; build it with `python -m beacon.data.build`")
    if batch_size % group:
        raise SystemExit(f"train_step.py: batch {batch_size} is not a multiple of group {group}")
    split = open_split(cfg.data.root, "train")
    starts = split.observation_starts
    observations = [k for k in range(len(starts) - 1) if starts[k + 1] - starts[k] >= group][: batch_size // group]
    return collate([split[starts[k] + j] for k in observations for j in range(group)])


def overrides_of(spec: str) -> list[str]:
    """``NAME@KEY=VALUE,…`` (or ``NAME``) -> the compose overrides ``["experiment=NAME", "KEY=VALUE", …]``."""
    name, _, rest = spec.partition("@")
    return [f"experiment={name}", *(o for o in rest.split(",") if o)]


@dataclass
class Row:
    """One measured row: its labels, one optimiser step (forward, backward, AdamW) and its timings."""

    stage: str
    experiment: str
    group: int
    loss: Callable[[], torch.Tensor]
    optimiser: torch.optim.Optimizer
    timer: ForwardTimer
    times: list[float] = field(default_factory=list)
    steps: int = 0

    def step(self) -> float:
        with self.timer.freespace():
            start = time.perf_counter()
            self.optimiser.zero_grad(set_to_none=True)
            self.loss().backward()
            self.optimiser.step()
            seconds = time.perf_counter() - start
        self.steps += 1
        return seconds

    def result(self) -> dict:
        forward = {k: v / self.steps for k, v in self.timer.seconds.items()}
        return {
            "stage": self.stage,
            "experiment": self.experiment,
            "group": self.group,
            "step_s": statistics.median(self.times),
            "forward": forward,
        }


def without_feature_cache(model) -> None:
    """Turn off the frozen image encoder's feature cache, if the model has one: a benchmark repeats one batch, on
    which a cache would hit at every step."""
    image_branch = model.components()["image_branch"]
    if getattr(image_branch, "feature_cache", None) is not None:
        image_branch.feature_cache = None


def stage2(experiment: str, batch_size: int, group: int) -> Row:
    cfg = compose(overrides_of(experiment))
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    module = Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2))
    model = module.model.train()
    timer = ForwardTimer()
    parts = model.components()
    without_feature_cache(model)
    for name in ("vlm", "image_branch", "geometry_branch", "gate", "head", "loss"):
        timer.attach(name, parts[name])
    batch = _batch(cfg, batch_size, group)
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)
    return Row("stage2", experiment, group, lambda: model.loss(model(batch).head, batch), optimiser, timer)


def stage1(batch_size: int, group: int) -> Row:
    cfg = compose(["experiment=full"])
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    module = Stage1Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage1)).train()
    timer = ForwardTimer()
    timer.attach("vlm", module.vlm)
    batch = _batch(cfg, batch_size, group)
    optimiser = torch.optim.AdamW(module.parameters(), lr=1e-4)
    loss = lambda: module.loss(module.vlm(batch, answers=batch["stage1_answer"]), batch)  # noqa: E731
    return Row("stage1", "full", group, loss, optimiser, timer)


def measure(rows: list[Row], rounds: int, repeats: int) -> list[dict]:
    """One warm-up step per row, then ``rounds`` rounds in which every row takes ``repeats`` timed steps in turn,
    so that a machine whose speed drifts during the run slows every row alike."""
    for row in rows:
        row.step()
    for _ in range(rounds):
        for row in rows:
            row.times += [row.step() for _ in range(repeats)]
    return [row.result() for row in rows]


def markdown(rows: list[dict], batch_size: int, rounds: int, repeats: int) -> str:
    lines = [
        "### Train step",
        "",
        machine_description(),
        "",
        f"Median of {rounds} alternating rounds × {repeats} optimiser steps (forward + backward + AdamW) per row, "
        f"every row taking its steps in turn in each round, on one real batch of {batch_size} from "
        "the train split; the forward time of each component is the mean per step (`head` includes the fusion "
        "decoder, `gate` excludes the branches). `group` 1: every sample its own observation (the per-sample "
        "reference); `group` k: k instructions of each of B / k observations, the views encoded once each. "
        "`ratio` = s / step over the group-1 step of the first row of the same experiment name (below 1 is "
        "faster). "
        "`python experiments/benchmarks/train_step.py`.",
        "",
        "| stage | experiment | group | s / step | ratio | " + " | ".join(f"{c} fwd s" for c in COMPONENTS) + " |",
        "|---|---|---:|---:|---:|" + "---:|" * len(COMPONENTS),
    ]
    reference: dict[tuple[str, str], float] = {}
    for r in rows:
        if r["group"] == 1:
            reference.setdefault((r["stage"], r["experiment"].partition("@")[0]), r["step_s"])
    for row in rows:
        forward = [f"{row['forward'][c]:.3f}" if c in row["forward"] else "—" for c in COMPONENTS]
        ratio = row["step_s"] / reference[row["stage"], row["experiment"].partition("@")[0]]
        lines.append(
            f"| {row['stage']} | {row['experiment']} | {row['group']} | {row['step_s']:.3f} | {ratio:.2f} | "
            + " | ".join(forward)
            + " |"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lines += ["", f"Peak resident memory of the benchmark process: {peak:.0f} MiB."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--experiments",
        nargs="+",
        default=[
            "full@model.fusion.work_stride=1",
            "full",
            "full@model.fusion.fused_channels=128,model.fusion.nav_channels=64",
            "full_foundation",
            "full_xattn",
            "vlm_point_head",
            "full_guess_image_foundation",
        ],
    )
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--group", type=int, default=4, help="instructions per observation of the shared rows")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=2, help="steps per row in each round")
    parser.add_argument("--write", help="markdown file whose train_step section is replaced")
    args = parser.parse_args()
    torch.manual_seed(0)
    groups = (1, args.group)
    experiments = list(dict.fromkeys(args.experiments))
    rows = [stage1(args.batch_size, g) for g in groups]
    rows += [stage2(e, args.batch_size, g) for e in experiments for g in groups]
    results = measure(rows, args.rounds, args.repeats)
    text = markdown(results, args.batch_size, args.rounds, args.repeats)
    print(text)
    if args.write:
        write_section(args.write, "train_step", text)


if __name__ == "__main__":
    main()

"""Shared by the benchmark scripts: describe the machine, time a call, and replace one script's section of a markdown
file."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import re
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

REPO_ROOT = Path(__file__).resolve().parents[2]


def compose(overrides: list[str]):
    """The config for ``overrides`` with paths resolved against the repository root, wherever the script is started
    from (so ``data/`` is the repository's dataset, never a new one beside the script)."""
    from beacon.config import compose as compose_config

    return compose_config([f"paths.root_dir={REPO_ROOT}", *overrides])


def machine_description() -> str:
    """One line: CPU model, cores, torch threads, accelerator, versions and date."""
    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        match = re.search(r"^model name\s*:\s*(.+)$", cpuinfo.read_text(), re.MULTILINE)
        cpu = match.group(1).strip() if match else cpu
    accelerator = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    try:
        scatter = importlib.metadata.version("torch-scatter")
    except importlib.metadata.PackageNotFoundError:
        scatter = "not installed"
    return (
        f"Machine: {cpu}, {os.cpu_count()} cores, torch threads {torch.get_num_threads()}, {accelerator}; "
        f"torch {torch.__version__}, torch-scatter {scatter}; run {datetime.date.today().isoformat()}."
    )


def write_section(path: str | Path, name: str, body: str) -> None:
    """Replace the text between ``<!-- bench:NAME:start -->`` and ``<!-- bench:NAME:end -->`` (appended if absent)."""
    path = Path(path)
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    start, end = f"<!-- bench:{name}:start -->", f"<!-- bench:{name}:end -->"
    block = f"{start}\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.DOTALL)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``repeats`` calls of ``fn`` after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)

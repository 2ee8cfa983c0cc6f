"""The benchmark's cumsum-trick reference is itself correct, and the script writes its markdown section."""

from __future__ import annotations

import bev_pool as bench  # experiments/benchmarks, put on the path by conftest.py
import torch
from benchmark_report import write_section

from beacon.geometry import BEVGrid, bev_pool


def test_cumsum_trick_reference_equals_bev_pool_sum() -> None:
    grid = BEVGrid(1.0, 0.25)
    xy = torch.rand(500, 2, dtype=torch.float64) * 3 - 1.5
    features = torch.randn(500, 4, dtype=torch.float64)
    assert torch.allclose(bench.cumsum_trick_pool(features, xy, grid), bev_pool(features, xy, grid, "sum"))


def test_run_and_write_section(tmp_path) -> None:
    rows, memcpy = bench.run([2000], [8], repeats=1)
    assert memcpy > 0 and {r["name"] for r in rows} >= {"cumsum trick (reference)", "torch"}
    target = tmp_path / "benchmarks.md"
    target.write_text("# Benchmarks\n\nintro\n")
    write_section(target, "bev_pool", bench.markdown(rows, 1))
    write_section(target, "bev_pool", "second version")  # replaced, not appended
    text = target.read_text()
    assert text.count("<!-- bench:bev_pool:start -->") == 1 and "second version" in text and "intro" in text

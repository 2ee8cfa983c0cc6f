"""`python -m beacon.doctor` reports what a user needs to debug an installation."""

from __future__ import annotations

import sys

import torch

from beacon import doctor
from beacon.config import compose
from beacon.geometry.scatter import torch_scatter_available
from tests import processes


def test_report_covers_versions_backend_accelerator_flags_and_paths() -> None:
    rows = doctor.report(compose(["paths.data_dir=/nowhere/data"]))
    sections = {section for section, _, _ in rows}
    assert {"system", "package", "backend", "accelerator", "offline", "paths"} <= sections
    values = {(section, item): value for section, item, value in rows}
    assert values[("package", "torch")].startswith("2.")
    expected = "ok" if torch_scatter_available() else "not installed"
    assert values[("backend", "torch-scatter")].startswith(expected)
    native = torch.ops.mkldnn._is_mkldnn_bf16_supported()
    assert values[("backend", "CPU bf16")].startswith("native" if native else "emulated")
    assert ("offline", "HF_HUB_OFFLINE") in values and values[("paths", "data_dir")] == "/nowhere/data (missing)"


def test_cli_runs() -> None:
    out = processes.run([sys.executable, "-m", "beacon.doctor"])
    assert out.returncode == 0, out.stderr
    assert "beacon doctor" in out.stdout and "torch-scatter" in out.stdout

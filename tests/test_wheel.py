"""A wheel (non-editable) install carries the config tree: ``python -m beacon.train experiment=smoke`` runs from a
directory outside the repository with the wheel's beacon the one imported."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests import processes
from tests.conftest import REPO_ROOT
from tests.lit.conftest import smoke


def _run(*command: str, **options) -> subprocess.CompletedProcess:
    result = processes.run(command, **options)
    assert result.returncode == 0, result.stderr[-3000:]
    return result


@pytest.mark.slow
def test_a_wheel_install_trains_the_smoke_experiment_from_another_directory(tmp_path) -> None:
    source = tmp_path / "source"  # a copy: building writes build/ and *.egg-info beside the sources
    shutil.copytree(REPO_ROOT / "conf", source / "conf")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    shutil.copytree(REPO_ROOT / "src", source / "src", symlinks=True, ignore=ignore)  # src/beacon/conf stays a link
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO_ROOT / name, source / name)
    pip = (sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet")
    _run(*pip, "wheel", "--no-deps", "--no-build-isolation", "--wheel-dir", str(tmp_path / "dist"), str(source))
    (wheel,) = (tmp_path / "dist").glob("beacon_nav-*.whl")
    target = tmp_path / "site"
    _run(*pip, "install", "--no-deps", "--target", str(target), str(wheel))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    imported = _run(
        sys.executable,
        "-c",
        "import beacon, beacon.config; print(beacon.__file__); print(beacon.config.CONFIG_DIR)",
        cwd=elsewhere,
        env=env,
    )
    module_file, config_dir = (Path(line) for line in imported.stdout.split())
    assert module_file == target / "beacon" / "__init__.py" and config_dir == target / "beacon" / "conf"
    assert not (config_dir / "config.yaml").is_symlink() and (config_dir / "experiment" / "smoke.yaml").is_file()
    catalogue = _run(sys.executable, "-m", "beacon.registry", cwd=elsewhere, env=env).stdout
    assert "registered components" in catalogue and "(missing)" not in catalogue  # every config file found
    smoke(tmp_path, own_data=True, cwd=elsewhere, env=env)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["val"]["count"] == 12  # conf/experiment/smoke.yaml's val_size
    assert not list(elsewhere.iterdir()), "the run went to hydra.run.dir, nothing into the current directory"

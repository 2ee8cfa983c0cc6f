"""Running the entry points as a user would: subprocesses on a tiny dataset under the test's tmp_path."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def beacon(module: str, *arguments: str, timeout: int = 600, **run) -> subprocess.CompletedProcess:
    """``python -m beacon.<module> ARGUMENTS`` (``run``: more of subprocess.run's arguments, e.g. ``cwd``, ``env``);
    fails the test with the end of stderr when it exits non-zero."""
    result = subprocess.run(
        [sys.executable, "-m", f"beacon.{module}", *arguments], capture_output=True, text=True, timeout=timeout, **run
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result


def smoke(tmp_path: Path, *overrides: str, **run) -> subprocess.CompletedProcess:
    """The smoke experiment with its data under tmp_path/data and its run in tmp_path/run (or as overridden)."""
    return beacon(
        "train",
        "experiment=smoke",
        f"paths.data_dir={tmp_path / 'data'}",
        f"hydra.run.dir={tmp_path / 'run'}",
        *overrides,
        **run,
    )

"""Running the entry points as a user would: subprocesses on a tiny dataset under the test's tmp_path."""

from __future__ import annotations

import atexit
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from tests import processes


def beacon(module: str, *arguments: str, **popen) -> subprocess.CompletedProcess:
    """``python -m beacon.<module> ARGUMENTS`` (``popen``: more of Popen's arguments, e.g. ``cwd``, ``env``), waited on
    by its progress: its output and the files under the absolute paths its ``key=path`` overrides name (its run
    folder, its data). Fails the test with the end of stderr when it exits non-zero."""
    named = (Path(argument.partition("=")[2]) for argument in arguments)
    result = processes.run(
        [sys.executable, "-m", f"beacon.{module}", *arguments], [p for p in named if p.is_absolute()], **popen
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result


_SHARED_DATA: list[Path] = []


def shared_data_dir() -> Path:
    """The ``paths.data_dir`` that every test reading the smoke experiment's dataset shares: the first run there builds
    it (``<dir>/smoke``), the others read it. Removed when the session ends. A test that changes the data's config
    or the data itself uses a folder of its own."""
    if not _SHARED_DATA:
        _SHARED_DATA.append(Path(tempfile.mkdtemp(prefix="beacon-smoke-data-")))
        atexit.register(shutil.rmtree, _SHARED_DATA[0], True)
    return _SHARED_DATA[0]


def smoke(tmp_path: Path, *overrides: str, own_data: bool = False, **popen) -> subprocess.CompletedProcess:
    """The smoke experiment with its run in tmp_path/run (or as overridden), on the shared smoke dataset
    (:func:`shared_data_dir`), or with ``own_data`` on one built under tmp_path/data. Each run trains its own Stage 1
    (``stage1_reuse=false`` unless overridden): runs side by side in one tmp_path would otherwise share it."""
    data_dir = tmp_path / "data" if own_data else shared_data_dir()
    return beacon(
        "train",
        "experiment=smoke",
        f"paths.data_dir={data_dir}",
        f"hydra.run.dir={tmp_path / 'run'}",
        "stage1_reuse=false",
        *overrides,
        **popen,
    )

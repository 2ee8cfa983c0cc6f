"""Where a result came from: the commit of the source that produced it."""

from __future__ import annotations

import subprocess
from pathlib import Path


def git_commit() -> str | None:
    """The commit the beacon source is checked out at, with ``-dirty`` when it has uncommitted changes; None when
    this source is not a checkout's ``src/beacon`` (an installed wheel, even inside another git repository)."""
    here = Path(__file__).parent
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, timeout=10, cwd=here
        ).stdout.strip()
        if not top or Path(top).resolve() != here.parents[1].resolve():  # not beacon's own checkout (a wheel)
            return None
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, cwd=here)
        commit = commit.stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=30,
            cwd=here,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if status else commit

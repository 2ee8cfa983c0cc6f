"""Where a result came from: the commit of the source that produced it."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

#: The folders (relative to the checkout) whose files decide what beacon computes: its source and its configs.
SOURCE_FOLDERS = ("src", "conf")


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


def source_state() -> str | None:
    """The source exactly, for deciding whether two processes compute the same thing: the commit, and when the
    checkout has changes, ``+`` and 16 hex digits of the sha256 of ``git diff HEAD`` and of the files under
    :data:`SOURCE_FOLDERS` that git does not track yet (nor ignores). None when :func:`git_commit` is None."""
    commit = git_commit()
    if commit is None:
        return None
    commit = commit.removesuffix("-dirty")
    top = Path(__file__).parents[2]
    try:
        diff = subprocess.run(["git", "diff", "HEAD", "--binary"], capture_output=True, timeout=60, cwd=top).stdout
        untracked = subprocess.run(
            ["git", "ls-files", "--others", "--exclude-standard", "-z", "--", *SOURCE_FOLDERS],
            capture_output=True,
            timeout=30,
            cwd=top,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    names = sorted(n for n in untracked.split(b"\0") if n)
    if not diff and not names:
        return commit
    digest = hashlib.sha256(diff)
    for name in names:
        digest.update(name + b"\0" + (top / name.decode()).read_bytes())
    return f"{commit}+{digest.hexdigest()[:16]}"

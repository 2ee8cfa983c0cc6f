"""beacon.provenance.source_state: the commit, and a digest of exactly the uncommitted source when there is any."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


def _state(checkout: Path) -> str:
    code = "from beacon.provenance import source_state; print(source_state())"
    env = {**os.environ, "PYTHONPATH": str(checkout / "src")}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=checkout)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


@pytest.fixture
def clone(tmp_path) -> Path:
    """A clone of this repository with this working tree's provenance module committed (the code under test)."""
    clone = tmp_path / "c"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    module = Path("src") / "beacon" / "provenance.py"
    (clone / module).write_text((ROOT / module).read_text())
    git = ["git", "-c", "user.name=test", "-c", "user.email=test@example.org", "commit", "-q", "--allow-empty"]
    subprocess.run([*git, "-am", "the provenance module under test"], cwd=clone, check=True)
    return clone


def test_a_clean_checkout_is_its_commit_and_each_change_of_source_is_another_state(clone) -> None:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=clone, capture_output=True, text=True).stdout.strip()
    assert _state(clone) == commit
    module = clone / "src" / "beacon" / "provenance.py"
    original = module.read_text()
    module.write_text(original + "\n# a change\n")
    changed = _state(clone)
    assert changed.startswith(f"{commit}+") and len(changed.split("+")[1]) == 16
    assert _state(clone) == changed  # the same change, the same state
    module.write_text(original + "\n# another change\n")
    assert _state(clone) not in (changed, commit)
    module.write_text(original)
    assert _state(clone) == commit
    new_file = clone / "src" / "beacon" / "untracked_module.py"
    new_file.write_text("VALUE = 1\n")
    with_file = _state(clone)
    assert with_file.startswith(f"{commit}+") and with_file != changed  # a new module counts too
    new_file.write_text("VALUE = 2\n")
    assert _state(clone) != with_file
    new_file.unlink()
    (clone / "src" / "beacon" / "__pycache__").mkdir(exist_ok=True)
    (clone / "src" / "beacon" / "__pycache__" / "x.pyc").write_bytes(b"ignored by .gitignore")
    assert _state(clone) == commit

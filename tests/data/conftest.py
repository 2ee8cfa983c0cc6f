"""Building small datasets (a 72/24-sample build takes seconds); the session fixtures are in tests/conftest.py."""

from __future__ import annotations

from pathlib import Path

from beacon.config import compose
from beacon.data.builder import build


def build_tiny(root: Path, *extra: str) -> Path:
    cfg = compose([f"data.root={root}", "data.train_size=72", "data.val_size=24", *extra])
    build(cfg.data)
    return root

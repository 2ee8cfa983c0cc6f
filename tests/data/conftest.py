"""Small datasets built once per test session (a 72/24-sample build takes seconds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from beacon.config import compose
from beacon.data.build import build


def build_tiny(root: Path, *extra: str) -> Path:
    cfg = compose([f"data.root={root}", "data.train_size=72", "data.val_size=24", *extra])
    build(cfg.data)
    return root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    return build_tiny(tmp_path_factory.mktemp("tiny") / "data")


@pytest.fixture(scope="session")
def tiny_oracle_dataset(tmp_path_factory) -> Path:
    return build_tiny(tmp_path_factory.mktemp("tiny_oracle") / "data", "data.region_source=oracle")

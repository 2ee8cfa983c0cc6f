"""Shared test fixtures: the seed, the repository root, and small datasets built once per session."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

REPO_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)


@pytest.fixture
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    from tests.data.conftest import build_tiny

    return build_tiny(tmp_path_factory.mktemp("tiny") / "data")


@pytest.fixture(scope="session")
def tiny_oracle_dataset(tmp_path_factory) -> Path:
    from tests.data.conftest import build_tiny

    return build_tiny(tmp_path_factory.mktemp("tiny_oracle") / "data", "data.region_source=oracle")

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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files marked ``slow`` first (a stable sort keeps the order within each part): the parallel workers of
    ``make test`` then start the long ones early and the short ones fill in around them."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)

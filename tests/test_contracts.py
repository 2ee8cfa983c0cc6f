"""Every registered component passes the contract of its kind, built from its own config file."""

from __future__ import annotations

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from beacon import registry
from beacon.geometry.scatter import torch_scatter_available
from tests.contracts import contracts

ENTRIES = registry.entries()
NEEDS = {("scatter", "torch_scatter"): torch_scatter_available}


def test_every_kind_has_a_contract() -> None:
    missing = {k.name for k in registry.kinds()} - set(contracts())
    assert not missing, f"kinds without a contract module in tests/contracts/: {sorted(missing)}"


@pytest.mark.parametrize("entry", ENTRIES, ids=[f"{e.kind}-{e.name}" for e in ENTRIES])
def test_component_contract(entry: registry.Entry, repo_root) -> None:
    available = NEEDS.get((entry.kind, entry.name))
    if available is not None and not available():
        pytest.skip(f"{entry.kind} {entry.name} needs an optional extension")
    component = instantiate(OmegaConf.load(repo_root / entry.config_file))
    assert isinstance(component, entry.cls)
    contracts()[entry.kind](component)

"""Every registered component passes the contract of its kind, built from its config file as the app builds it.

A component's config may interpolate the root config (``${data.grid.extent_m}``), so each one is composed into
the root config with ``model/<kind>=<name>``
(``+model/...`` for a group the root defaults lack) and built from ``cfg.model.<kind>`` the way the model builder
does, with the run-time values of :mod:`tests.contracts.context` for constructor arguments its config leaves out.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import DictConfig

from beacon import registry
from beacon.config import compose
from beacon.geometry.scatter import torch_scatter_available
from beacon.models.composed import instantiate_with
from tests.contracts import context, contracts

ENTRIES = registry.entries()
NEEDS = {
    ("scatter", "torch_scatter"): torch_scatter_available,
    # A pretrained checkpoint is a local folder the user provides; tests/models/test_vlm.py covers this class on a
    # tiny folder in the same -hf layout.
    ("vlm", "internvl_hf"): lambda: Path(str(compose(["model/vlm=internvl_hf"]).model.vlm.pretrained_path)).is_dir(),
}
#: Components a kind's configs refer to, chosen where the root defaults do not choose them already.
COMPANIONS = {"pos3d": {"vlm": "tiny"}}


def compose_model(choices: dict[str, str], fill_in: dict[str, str] | None = None) -> DictConfig:
    """The root config with ``choices`` (kind -> name), plus the ``fill_in`` ones the root defaults lack."""
    in_defaults = set(compose().model)
    choices = {k: n for k, n in (fill_in or {}).items() if k not in in_defaults} | choices
    return compose([f"{'' if k in in_defaults else '+'}model/{k}={n}" for k, n in choices.items()])


def component_config(kind: str, name: str) -> DictConfig:
    """The ``model.<kind>`` node of the root config composed with that component (and its companions)."""
    return compose_model({kind: name}, COMPANIONS.get(kind)).model[kind]


def test_every_kind_has_a_contract() -> None:
    missing = {k.name for k in registry.kinds()} - set(contracts())
    assert not missing, f"kinds without a contract module in tests/contracts/: {sorted(missing)}"


@pytest.mark.parametrize("entry", ENTRIES, ids=[f"{e.kind}-{e.name}" for e in ENTRIES])
def test_component_contract(entry: registry.Entry) -> None:
    available = NEEDS.get((entry.kind, entry.name))
    if available is not None and not available():
        pytest.skip(f"{entry.kind} {entry.name} needs an optional extension or a local checkpoint")
    component = instantiate_with(component_config(entry.kind, entry.name), context.values())
    assert isinstance(component, entry.cls)
    contracts()[entry.kind](component)

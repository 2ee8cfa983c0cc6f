"""docs/adding_a_module.md works as written: its class and YAML add a gate that composes, builds and passes the
gate contract, with no other edit."""

from __future__ import annotations

import importlib.util
import re
import sys

import pytest
from omegaconf import OmegaConf

from beacon.config import CONFIG_DIR, compose
from beacon.geometry import BEVGrid
from beacon.models.composed import build_model
from beacon.registry import REGISTRY
from tests.contracts import gate as gate_contract

DOC = CONFIG_DIR.parent / "docs" / "adding_a_module.md"


@pytest.fixture
def threshold_gate(tmp_path):
    """Write the page's two files where the page says, import the class, and undo both afterwards."""
    text = DOC.read_text()
    code = re.search(r"```python\n(.*?)```", text, re.DOTALL).group(1)
    yaml = re.search(r"```yaml\n(.*?)```", text, re.DOTALL).group(1)
    module_path = tmp_path / "threshold.py"
    module_path.write_text(code)
    spec = importlib.util.spec_from_file_location("beacon.models.gate.threshold", module_path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    config_path = CONFIG_DIR / "model" / "gate" / "threshold.yaml"
    config_path.write_text(yaml)
    try:
        yield module.ThresholdGate
    finally:
        config_path.unlink()
        REGISTRY.entries["gate"].pop("threshold", None)
        sys.modules.pop(spec.name, None)


def test_the_worked_example(threshold_gate) -> None:
    assert REGISTRY.get("gate", "threshold") is threshold_gate
    cfg = compose(["experiment=full", "model/gate=threshold"])
    assert OmegaConf.select(cfg, "model.gate.threshold") == 0.5
    model = build_model(cfg.model, BEVGrid(6.4, 0.2))
    gate = model.bev_encoder.gate
    assert isinstance(gate, threshold_gate)
    gate_contract.check(gate)

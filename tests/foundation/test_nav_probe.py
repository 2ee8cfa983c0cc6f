"""experiments/foundation/nav_probe.py: the ego targets' labels and the linear probe on F_NAV."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from nav_probe import guess_within, label_of, linear_probe

from beacon.models.kinds import Referent
from beacon.sim.procedural.instructions import EGO_DISTANCES_M, EGO_TURNS


def test_an_ego_instruction_names_its_relation_and_distance_class_and_its_ideal_point():
    index, x, y = label_of({"instruction": "turn to your left and walk 2.5 meters", "relation": "turn left"})
    assert index == 1 * len(EGO_DISTANCES_M) + 1  # the second relation, the second distance
    assert (x, y) == pytest.approx((0.0, 2.5), abs=1e-9)
    index, x, y = label_of({"instruction": "go 3 meters behind you", "relation": "turn around"})
    assert index == list(EGO_TURNS).index("turn around") * len(EGO_DISTANCES_M) + EGO_DISTANCES_M.index(3.0)
    assert (x, y) == pytest.approx((-3.0, 3.0 * math.sin(math.pi)), abs=1e-9)


def _features(labels: torch.Tensor, informative: bool, generator: torch.Generator) -> torch.Tensor:
    noise = torch.randn(len(labels), 24, generator=generator)
    if not informative:
        return noise
    return noise + 6.0 * torch.nn.functional.one_hot(labels, 24).float()


def _relation_only(labels: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Features that name a target's relation and nothing of its distance."""
    return _features(labels // len(EGO_DISTANCES_M), True, generator)


def test_the_probe_reads_features_that_carry_the_class_and_not_features_that_do_not():
    generator = torch.Generator().manual_seed(0)
    classes = len(EGO_TURNS) * len(EGO_DISTANCES_M)
    train_y = torch.randint(0, classes, (800,), generator=generator)
    test_y = torch.randint(0, classes, (400,), generator=generator)
    separable = linear_probe(
        _features(train_y, True, generator), train_y, _features(test_y, True, generator), test_y, classes
    )
    assert separable == pytest.approx({"target": 100.0, "relation": 100.0, "distance": 100.0}, abs=1.0)
    blind = linear_probe(
        _features(train_y, False, generator), train_y, _features(test_y, False, generator), test_y, classes
    )
    # chance: 1/16 of the targets, 1/4 of the relations and distances
    assert blind["target"] < 15.0 and blind["relation"] < 40.0 and blind["distance"] < 40.0
    relation_only = linear_probe(
        _relation_only(train_y, generator), train_y, _relation_only(test_y, generator), test_y, classes
    )
    assert relation_only["relation"] > 99.0 and relation_only["distance"] < 40.0


class _Guesser(torch.nn.Module):
    """A stand-in model whose nav guess puts all its mass on a fixed cell per sample."""

    CELLS = torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])

    def __init__(self, guess_fusion: bool) -> None:
        super().__init__()
        self.head = SimpleNamespace(fusion=SimpleNamespace(guess=torch.nn.Linear(1, 1) if guess_fusion else None))

    def forward(self, batch: dict):
        log_p = torch.full((len(batch["cell"]), 1, 4), -1e9)
        log_p[torch.arange(len(batch["cell"])), 0, batch["cell"]] = 0.0
        return SimpleNamespace(head=SimpleNamespace(guess=Referent(log_p, self.CELLS)))


def test_the_guess_is_scored_by_its_most_likely_cells_distance_to_the_target():
    # guessed cells at x = 0, 1, 3, 3 m; targets 0.4, 2.2, 1.9 and 3.0 m away from them
    batches = [
        {"cell": torch.tensor([0, 1]), "target_xy": torch.tensor([[0.4, 0.0], [1.0, 2.2]])},
        {"cell": torch.tensor([3, 3]), "target_xy": torch.tensor([[1.1, 0.0], [3.0, 3.0]])},
    ]
    assert guess_within(_Guesser(True), batches) == pytest.approx({"0.5": 25.0, "1": 25.0, "1.5": 25.0})
    batches[1]["target_xy"][1] = torch.tensor([3.0, 1.2])  # now 1.2 m off
    assert guess_within(_Guesser(True), batches) == pytest.approx({"0.5": 25.0, "1": 25.0, "1.5": 50.0})
    assert guess_within(_Guesser(False), batches) is None

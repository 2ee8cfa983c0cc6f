"""The counterfactual-swap and corrupted-reference diagnostics against two hand-made models: one that reads the
instruction (it follows every swap, and is lost when the reference names nothing) and one that ignores it."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch

from beacon.data import open_split
from beacon.metrics.evaluation import evaluate, swap_moves


class _Oracle(torch.nn.Module):
    """Answers the target of the instruction it is asked about its sample's observation (the sample's own or its
    counterfactual one); with ``ignore_words``, the sample's original target whatever it is asked."""

    def __init__(self, dataset, ignore_words: bool) -> None:
        super().__init__()
        self.targets = {}
        for i in range(len(dataset)):
            sample = dataset[i]
            self.targets[(sample["sample_id"], sample["instruction"])] = sample["target_xy"]
            self.targets[sample["sample_id"]] = sample["target_xy"]
            if sample["counterfactual"]:
                counterfactual = sample["counterfactual"]
                self.targets[(sample["sample_id"], counterfactual["instruction"])] = counterfactual["target_xy"]
        self.ignore_words = ignore_words

    def forward(self, batch):
        pairs = zip(batch["sample_id"], batch["instruction"], strict=True)
        # Asked about an object that is not there, the reading model turns round (behind the agent: ≥ 3.6 m off).
        xy = [
            self.targets[sample_id]
            if self.ignore_words
            else self.targets.get((sample_id, text), -self.targets[sample_id])
            for sample_id, text in pairs
        ]
        return SimpleNamespace(xy=torch.tensor([list(map(float, p)) for p in xy]), head=SimpleNamespace(logits=None))

    def predict_xy(self, output):
        return output.xy


@pytest.mark.parametrize("ignore_words, follows", [(False, 100.0), (True, 0.0)])
def test_follows_swap_separates_reading_from_ignoring(tiny_dataset, tmp_path, ignore_words, follows) -> None:
    dataset = open_split(tiny_dataset, "val")
    metrics, _ = evaluate(_Oracle(dataset, ignore_words), dataset, tmp_path, {})
    swap = metrics["swap"]
    expected = sum(1 for i in range(len(dataset)) if dataset[i]["counterfactual"])
    assert swap["count"] == expected > 0
    assert swap["follows_swap"] == follows and swap["moved"] == follows
    assert swap["original"]["euc_acc_mean"] == 100.0
    assert (swap["swapped"]["euc_acc_mean"] == 100.0) == (not ignore_words)
    corrupted = metrics["corrupted"]
    assert corrupted["count"] == expected
    assert corrupted["original"]["euc_acc_mean"] == 100.0
    assert corrupted["drop"] == (0.0 if ignore_words else corrupted["original"]["geo_acc_mean"])
    assert corrupted["moved"] == follows
    table = (tmp_path / "eval" / "table.md").read_text()
    assert "counterfactual swap" in table and "corrupted reference" in table and "chance levels" in table
    assert set(metrics["chance"]) == {"random_object", "random_traversable", "straight_ahead"}


def test_reusing_the_views_bev_features_changes_nothing(tiny_dataset) -> None:
    from beacon.data.datamodule import collate
    from tests.smoke_model import untrained_stage2

    model = untrained_stage2().model.eval()
    dataset = open_split(tiny_dataset, "val")
    batch = collate([dataset[i] for i in range(4)])
    batch["instruction"] = ["go behind the red sofa"] * 4
    with torch.no_grad():
        fresh = model(batch)
        reused = model(batch, bev=fresh.bev)
    assert fresh.bev is not None and torch.allclose(reused.head.logits, fresh.head.logits)


class _WrongOnCause(torch.nn.Module):
    """The true target, except for occluded samples whose occlusion cause is ``cause`` (answered 3.6 m or more off)."""

    def __init__(self, dataset, cause: str) -> None:
        super().__init__()
        self.samples = {dataset[i]["sample_id"]: dataset[i] for i in range(len(dataset))}
        self.cause = cause

    def forward(self, batch):
        xy = []
        for sample_id in batch["sample_id"]:
            sample = self.samples[sample_id]
            wrong = sample["occluded"] and sample["occlusion_cause"] == self.cause
            xy.append(list(map(float, -sample["target_xy"] if wrong else sample["target_xy"])))
        return SimpleNamespace(xy=torch.tensor(xy), head=SimpleNamespace(logits=None))

    def predict_xy(self, output):
        return output.xy


def test_occlusion_cause_breakdown_partitions_the_occluded_subset(tiny_dataset, tmp_path) -> None:
    dataset = open_split(tiny_dataset, "val")
    causes = [dataset[i]["occlusion_cause"] for i in range(len(dataset)) if dataset[i]["occluded"]]
    assert causes, "the tiny val split has no occluded sample"
    worst = max(set(causes), key=causes.count)
    metrics, _ = evaluate(_WrongOnCause(dataset, worst), dataset, tmp_path, {})
    breakdown = metrics["by_occlusion_cause"]
    assert {cause: block["count"] for cause, block in breakdown.items()} == {c: causes.count(c) for c in set(causes)}
    assert sum(block["count"] for block in breakdown.values()) == metrics["val_occluded"]["count"]
    for cause, block in breakdown.items():
        assert block["euc_acc_mean"] == (0.0 if cause == worst else 100.0)


def test_swap_moves_by_hand():
    """Cell 0.5 m. The new target at (4, 0); predictions before at (0, 0)."""
    before = torch.zeros(4, 2)
    after = torch.tensor([[1.0, 0.0], [0.4, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    new_target = torch.tensor([[4.0, 0.0]]).expand(4, 2)
    followed, moved = swap_moves(before, after, new_target, 0.5)
    # 1 m closer; 0.4 m closer (under a cell); sideways 1 m (0.12 m closer, moved); 1 m farther (moved)
    assert followed.tolist() == [True, False, False, False]
    assert moved.tolist() == [True, False, True, True]

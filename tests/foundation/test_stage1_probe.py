"""experiments/foundation/stage1_probe.py: the 16 templated answers, their scores, and the per-family shares."""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments" / "foundation"))

from stage1_probe import ANSWERS, answer_scores, direction_of, direction_probe, probe

from beacon.data.datamodule import collate
from beacon.data.stage1 import DIRECTIONS, answer
from beacon.data.store import open_split
from beacon.models.loss.lm import LanguageModellingLoss
from tests.smoke_model import untrained_stage2


def test_the_answers_are_every_direction_and_step_once() -> None:
    assert len(set(ANSWERS)) == 16
    assert [direction_of(a) for a in ANSWERS[::2]] == list(DIRECTIONS)
    assert answer((1.0, 1.0)) in ANSWERS and answer((-5.0, 0.1)) in ANSWERS


def test_each_score_is_the_answers_summed_log_likelihood_run_alone(tiny_dataset) -> None:
    """The batched scores against the training loss of one prompt with one answer at a time: its mean
    cross-entropy times the number of answer tokens (the words and the end of sequence), negated."""
    vlm = untrained_stage2().model.vlm.eval()
    samples = [open_split(tiny_dataset, "val")[k] for k in (0, 1)]
    got = answer_scores(vlm, samples)
    loss = LanguageModellingLoss()
    with torch.no_grad():
        for row, sample in enumerate(samples):
            for column in (0, 5, 15):
                output = vlm(collate([sample]), answers=[ANSWERS[column]])
                tokens = int((output.labels != -100).sum())
                expected = -float(loss(output, {})) * tokens
                assert float(got[row, column]) == pytest.approx(expected, rel=1e-4, abs=1e-4)


def test_the_shares_against_a_count_by_hand(tiny_dataset) -> None:
    """Per family: the chosen answers of the same scores, and the most common direction counted here."""
    vlm = untrained_stage2().model.vlm.eval()
    dataset = open_split(tiny_dataset, "val")
    result = probe(vlm, dataset, samples_per_batch=3)
    samples = [dataset[k] for k in range(len(dataset))]
    chosen = [ANSWERS[k] for k in answer_scores(vlm, samples).argmax(1).tolist()]
    assert result["all"]["samples"] == len(samples)
    for family in {s["family"] for s in samples}:
        rows = [k for k, s in enumerate(samples) if s["family"] == family]
        truth = [samples[k]["stage1_answer"] for k in rows]
        right = sum(direction_of(chosen[k]) == direction_of(t) for k, t in zip(rows, truth, strict=True))
        assert result[family]["direction"] == pytest.approx(100.0 * right / len(rows))
        assert result[family]["answer"] == pytest.approx(
            100.0 * sum(chosen[k] == t for k, t in zip(rows, truth, strict=True)) / len(rows)
        )
        most = Counter(direction_of(t) for t in truth).most_common(1)[0][1]
        assert result[family]["most_common_direction"] == pytest.approx(100.0 * most / len(rows))
        relations = {samples[k]["relation"] for k in rows}
        best = 0
        for r in relations:
            best += max(
                sum(samples[k]["relation"] == r and direction_of(samples[k]["stage1_answer"]) == d for k in rows)
                for d in DIRECTIONS
            )
        assert result[family]["most_common_direction_by_relation"] == pytest.approx(100.0 * best / len(rows))
        assert result[family]["most_common_direction_by_relation"] >= result[family]["most_common_direction"]


def test_the_nav_direction_probe_reads_a_code_and_not_noise() -> None:
    """States that hold the direction as a one-hot code (plus noise) are read at 100% in every family; pure
    noise at about chance (1/8), far below."""
    generator = torch.Generator().manual_seed(0)

    def states(n: int, informative: bool) -> tuple[torch.Tensor, list[dict]]:
        bins = torch.randint(0, len(DIRECTIONS), (n,), generator=generator)
        noise = torch.randn(n, 24, generator=generator)
        code = 5.0 * torch.nn.functional.one_hot(bins, 24).float() if informative else 0.0
        labels = [{"direction": DIRECTIONS[b], "family": ("ego", "landmark")[k % 2]} for k, b in enumerate(bins)]
        return noise + code, labels

    good = direction_probe(states(800, True), states(400, True))
    assert good == {"ego": 100.0, "landmark": 100.0, "all": 100.0}
    noise = direction_probe(states(800, False), states(400, False))
    assert noise["all"] < 25.0

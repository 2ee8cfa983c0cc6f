"""The referent supervision: cross-entropy of the fusion's referent distributions against the referred objects."""

from __future__ import annotations

import math

import pytest
import torch

from beacon.metrics.located import located_hits, located_share, located_xy
from beacon.models.kinds import HeadOutput, Referent
from beacon.models.loss.referent_cross_entropy import referent_loss
from beacon.models.loss.region_bce import RegionBCELoss

# four cells on a line, 1 m apart; the grid's half-extent is 2 m
CELLS = torch.tensor([[-1.5, 0.0], [-0.5, 0.0], [0.5, 0.0], [1.5, 0.0]])


def _referent() -> Referent:
    torch.manual_seed(0)
    return Referent(torch.log_softmax(torch.randn(3, 2, 4), dim=-1), CELLS)


def test_cross_entropy_against_a_naive_loop() -> None:
    referent, sigma = _referent(), 0.7
    # sample 0 names one object, sample 1 two ("between"), sample 2 none (an ego instruction)
    referred = [[[0.4, 0.1]], [[-1.2, 0.0], [1.0, 0.3]], []]
    terms = []
    for b, points in enumerate(referred):
        for r, (x, y) in enumerate(points):
            weights = [math.exp(-((cx - x) ** 2 + (cy - y) ** 2) / (2 * sigma**2)) for cx, cy in CELLS.tolist()]
            q = [w / sum(weights) for w in weights]
            terms.append(-sum(q[k] * float(referent.log_p[b, r, k]) for k in range(4)))
    expected = sum(terms) / len(terms)
    assert referent_loss(referent, referred, sigma, 2.0).item() == pytest.approx(expected, rel=1e-5)


def test_the_loss_is_smallest_when_the_distribution_is_the_target() -> None:
    sigma, referred = 0.5, [[[0.5, 0.0]]]
    q = torch.softmax(-((CELLS - torch.tensor([0.5, 0.0])) ** 2).sum(-1) / (2 * sigma**2), dim=0)
    exact = referent_loss(Referent(q.log()[None, None], CELLS), referred, sigma, 2.0)
    uniform = referent_loss(Referent(torch.full((1, 1, 4), -math.log(4)), CELLS), referred, sigma, 2.0)
    peaked_wrong = referent_loss(
        Referent(torch.log_softmax(torch.tensor([[[5.0, 0, 0, 0]]]), -1), CELLS), referred, sigma, 2.0
    )
    entropy = -(q * q.log()).sum()
    assert exact.item() == pytest.approx(entropy.item(), rel=1e-5)
    assert exact < uniform < peaked_wrong


def test_objects_outside_the_grid_and_samples_without_any_add_nothing() -> None:
    referent = _referent()
    inside = referent_loss(referent, [[[0.4, 0.1]], [], []], 0.5, 2.0)
    with_outside = referent_loss(referent, [[[0.4, 0.1]], [[3.5, 0.0]], []], 0.5, 2.0)
    assert with_outside.item() == pytest.approx(inside.item())
    nothing = referent_loss(referent, [[], [], []], 0.5, 2.0)
    assert nothing.item() == 0.0


def test_old_datasets_and_fusions_without_a_referent_are_refused_with_the_fix() -> None:
    with pytest.raises(ValueError, match="procedural-5"):
        referent_loss(_referent(), [[[0.4, 0.1]], None, []], 0.5, 2.0)
    loss = RegionBCELoss(pos_weight=10.0, referent_weight=1.0, grid_extent_m=2.0)
    batch = {"region_mask": torch.zeros(3, 4, 4, dtype=torch.bool), "referred_xy": [[[0.4, 0.1]], [], []]}
    with pytest.raises(ValueError, match="fusion=referent"):
        loss(HeadOutput("heatmap", logits=torch.zeros(3, 4, 4)), batch)
    with pytest.raises(ValueError, match="referent_weight"):
        RegionBCELoss(referent_weight=-1.0)


def test_region_bce_adds_the_weighted_referent_term_and_is_unchanged_without_it() -> None:
    torch.manual_seed(1)
    logits, referent = torch.randn(3, 4, 4), _referent()
    batch = {"region_mask": torch.rand(3, 4, 4) > 0.8, "referred_xy": [[[0.4, 0.1]], [[-1.2, 0.0]], []]}
    output = HeadOutput("heatmap", logits=logits, referent=referent)
    plain = RegionBCELoss(pos_weight=10.0)(output, batch)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        logits, batch["region_mask"].float(), pos_weight=torch.tensor(10.0)
    )
    assert plain.item() == pytest.approx(bce.item())
    weighted = RegionBCELoss(pos_weight=10.0, referent_weight=0.5, referent_sigma_m=0.4, grid_extent_m=2.0)(
        output, batch
    )
    extra = referent_loss(referent, batch["referred_xy"], 0.4, 2.0)
    assert weighted.item() == pytest.approx(bce.item() + 0.5 * extra.item(), rel=1e-6)


def test_region_bce_adds_the_weighted_guess_term_against_the_target_and_refuses_it_without_a_guess() -> None:
    torch.manual_seed(2)
    logits = torch.randn(3, 4, 4)
    guess = Referent(torch.log_softmax(torch.randn(3, 1, 4), dim=-1), CELLS)
    target_xy = torch.tensor([[0.4, 0.1], [-1.2, 0.0], [5.0, 0.0]])  # the third outside the grid: it adds nothing
    batch = {"region_mask": torch.rand(3, 4, 4) > 0.8, "target_xy": target_xy}
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        logits, batch["region_mask"].float(), pos_weight=torch.tensor(10.0)
    )
    # by hand: the mean over the two samples inside the grid of -sum q log p, q a Gaussian (sigma 0.4) at the target
    expected = 0.0
    for b in range(2):
        q = torch.softmax(-((CELLS - target_xy[b]) ** 2).sum(-1) / (2 * 0.4**2), dim=0)
        expected += -(q * guess.log_p[b, 0]).sum().item() / 2
    loss = RegionBCELoss(pos_weight=10.0, guess_weight=0.5, referent_sigma_m=0.4, grid_extent_m=2.0)
    output = HeadOutput("heatmap", logits=logits, guess=guess)
    assert loss(output, batch).item() == pytest.approx(bce.item() + 0.5 * expected, rel=1e-5)
    with pytest.raises(ValueError, match="nav_guess"):
        loss(HeadOutput("heatmap", logits=logits), batch)
    with pytest.raises(ValueError, match="guess_weight"):
        RegionBCELoss(guess_weight=-1.0)


def test_located_is_the_most_likely_cell_and_the_share_counts_hits_within_the_radius() -> None:
    log_p = torch.log_softmax(torch.tensor([[[0.0, 3.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 3.0]]]), dim=-1)
    located = located_xy(Referent(log_p, CELLS))
    assert torch.equal(located, torch.tensor([[[-0.5, 0.0]], [[1.5, 0.0]]]))
    # sample 0's object is 0.6 m from its located cell (a hit at 1 m), sample 1's 2.5 m (a miss), sample 2 has none
    share = located_share(torch.tensor([[-0.5, 0.0], [1.5, 0.0], [0.0, 0.0]]), [[[0.1, 0.0]], [[-1.0, 0.0]], []], 1.0)
    assert share == pytest.approx(50.0)
    assert math.isnan(located_share(torch.zeros(1, 2), [[]], 1.0))
    points = torch.tensor([[-0.5, 0.0], [1.5, 0.0], [0.0, 0.0]])
    rows, hits = located_hits(points, [[[0.1, 0.0]], [[-1.0, 0.0]], []], 1.0)
    assert rows == [0, 1] and hits.tolist() == [True, False]
    assert located_hits(torch.zeros(1, 2), [None], 1.0)[0] == []

"""fusion.offset_guess and loss.offset_weight: [NAV] reads the target's offset from the first referent, drawn at it."""

from __future__ import annotations

import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.models.fusion.referent import REFERENT_CHANNELS, ReferentFusion
from beacon.models.kinds import HeadOutput
from beacon.models.loss.referent_offset import frame_offset, offset_loss
from beacon.models.loss.region_bce import RegionBCELoss

GRID = BEVGrid(6.4, 0.2)  # G = 64, worked at 32


def test_the_frame_offset_is_along_and_across_the_agent_to_origin_direction_by_hand() -> None:
    # an origin straight ahead: along is +x, across +y (x forward, y left)
    got = frame_offset(torch.tensor([3.0, 0.5]), torch.tensor([2.0, 0.0]))
    torch.testing.assert_close(got, torch.tensor([1.0, 0.5]))
    # an origin to the left: along is +y, across (+y rotated 90° counter-clockwise) is −x
    got = frame_offset(torch.tensor([-1.0, 2.0]), torch.tensor([0.0, 2.0]))
    torch.testing.assert_close(got, torch.tensor([0.0, 1.0]))
    # a batch, and the length of the offset kept in any frame
    points, origins = torch.randn(5, 2), torch.randn(5, 2) + 3.0
    lengths = torch.linalg.vector_norm(frame_offset(points, origins), dim=-1)
    torch.testing.assert_close(lengths, torch.linalg.vector_norm(points - origins, dim=-1))


def _smooth_l1(d: float) -> float:
    """The smooth-L1 of one difference at β = 1 m, by hand."""
    return 0.5 * d * d if abs(d) < 1.0 else abs(d) - 0.5


def test_the_offset_loss_is_the_smooth_l1_over_the_samples_with_a_referent_in_the_grid() -> None:
    offset = torch.tensor([[0.5, 0.0], [1.0, 1.0], [0.0, 0.0], [2.0, -2.0]], requires_grad=True)
    referred = [[[2.0, 0.0]], [], [[9.0, 0.0]], [[0.0, 2.0], [1.0, 1.0]]]  # ego, outside the grid, two referents
    target = torch.tensor([[3.0, 0.5], [1.0, 1.0], [10.0, 0.0], [-1.0, 2.0]])
    # sample 0: true (1, 0.5), read (0.5, 0); sample 3 (first referent (0, 2)): true (0, 1), read (2, −2)
    by_hand = (_smooth_l1(0.5) + _smooth_l1(0.5) + _smooth_l1(2.0) + _smooth_l1(3.0)) / 4
    loss = offset_loss(offset, referred, target, GRID.extent_m)
    assert loss.item() == pytest.approx(by_hand, rel=1e-6)
    loss.backward()
    assert offset.grad[[1, 2]].abs().sum() == 0 and offset.grad[[0, 3]].abs().sum() > 0
    empty = offset_loss(offset, [[], [], [], []], target, GRID.extent_m)
    assert empty.item() == 0.0 and empty.requires_grad


def _fusion(**options) -> ReferentFusion:
    torch.manual_seed(0)
    return ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, **options).eval()


def _inputs():
    torch.manual_seed(1)
    bev, nav, hidden = torch.randn(2, 8, 64, 64), torch.randn(2, 16), torch.randn(2, 6, 16)
    return bev, nav, hidden, torch.ones(2, 6, dtype=torch.bool)


def test_the_offset_is_read_off_nav_alone_and_drawn_where_it_places_the_target() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion(offset_guess=True, offset_sigma_m=0.5), _inputs()
    assert fusion.layers[0][0].in_channels == _fusion().layers[0][0].in_channels + REFERENT_CHANNELS
    seen = {}
    fusion.layers[0].register_forward_pre_hook(lambda _, args: seen.__setitem__("x", args[0]))
    with torch.no_grad():
        out = fusion(bev, nav, hidden, mask)
        drawn = seen["x"][:, 64 + 5 + REFERENT_CHANNELS * 2 : 64 + 5 + REFERENT_CHANNELS * 3]
        mu = fusion.locate(fusion.encode_cells(bev), nav, hidden, mask)[1][:, 0]
        other_scene = fusion(torch.randn_like(bev), nav, torch.randn_like(hidden), mask)
        by_hand = fusion.text_norm(nav) @ fusion.offset.weight.T + fusion.offset.bias
    assert out.offset.shape == (2, 2) and out.offset.dtype == torch.float32
    torch.testing.assert_close(out.offset, by_hand)
    torch.testing.assert_close(other_scene.offset, out.offset)  # [NAV] alone
    size, cells = fusion.work_size, out.referent.cells
    for b in range(2):
        # the point μ_1 + along · u + across · u⊥, by hand, and the drawn peak at the cell nearest to it
        u = mu[b] / torch.linalg.vector_norm(mu[b])
        point = mu[b] + out.offset[b, 0] * u + out.offset[b, 1] * torch.stack([-u[1], u[0]])
        nearest = int(torch.linalg.vector_norm(cells - point, dim=-1).argmin())
        i, j = divmod(nearest, size)
        assert drawn[b, 0, i, j].item() == pytest.approx(1.0)
        # the Gaussian of σ 0.5 m: a cell 1 m further from the point is e^(−Δd² / 2σ²) as high on the drawn map
        weights = torch.exp(-((cells - point) ** 2).sum(-1) / (2 * 0.5**2))
        torch.testing.assert_close(drawn[b, 0].flatten(), weights / weights.max(), atol=1e-5, rtol=1e-4)
    fusion.train()
    fusion(bev, nav, hidden, mask).logits.sum().backward()
    assert fusion.offset.weight.grad.abs().sum() > 0  # the logits read the drawn offset
    assert _fusion()(bev, nav, hidden, mask).offset is None
    with pytest.raises(ValueError, match="offset_sigma_m"):
        _fusion(offset_guess=True, offset_sigma_m=0.0)


def test_region_bce_adds_the_offset_term_and_refuses_without_an_offset() -> None:
    torch.manual_seed(3)
    logits = torch.randn(2, 4, 4)
    offset = torch.tensor([[0.5, 0.0], [0.0, 0.0]])
    batch = {
        "region_mask": torch.rand(2, 4, 4) > 0.8,
        "referred_xy": [[[2.0, 0.0]], []],
        "target_xy": torch.tensor([[3.0, 0.5], [1.0, 0.0]]),
    }
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        logits, batch["region_mask"].float(), pos_weight=torch.tensor(10.0)
    )
    loss = RegionBCELoss(pos_weight=10.0, offset_weight=2.0)
    terms = loss.terms(HeadOutput("heatmap", logits=logits, offset=offset), batch)
    assert set(terms) == {"region", "offset"}
    assert terms["offset"].item() == pytest.approx(2.0 * (_smooth_l1(0.5) + _smooth_l1(0.5)) / 2, rel=1e-6)
    torch.testing.assert_close(terms["region"], bce)
    with pytest.raises(ValueError, match="offset_guess=true"):
        loss(HeadOutput("heatmap", logits=logits), batch)
    with pytest.raises(ValueError, match=r"'offset_weight': -1\.0"):
        RegionBCELoss(offset_weight=-1.0)

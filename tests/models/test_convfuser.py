"""fusion=convfuser: the paper's decoder, and its optional guess of the target read off [NAV] and referent map of
its fused features, both for the loss alone."""

from __future__ import annotations

import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.models.fusion.convfuser import ConvFuserDecoder
from beacon.models.kinds import FusionOutput

GRID = BEVGrid(6.4, 0.2)  # G = 64


def _inputs():
    torch.manual_seed(1)
    bev, nav = torch.randn(2, 8, GRID.size, GRID.size), torch.randn(2, 16)
    return bev, nav, torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)


def _decoders() -> tuple[ConvFuserDecoder, ConvFuserDecoder]:
    torch.manual_seed(0)
    plain = ConvFuserDecoder(8, 16, GRID.size).eval()
    guessing = ConvFuserDecoder(8, 16, GRID.size, nav_guess=True, grid_extent_m=6.4, grid_cell_m=0.2).eval()
    missing, unexpected = guessing.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and sorted(missing) == ["guess.bias", "guess.weight", "guess_norm.bias", "guess_norm.weight"]
    return plain, guessing


def test_without_the_guess_the_decoder_returns_logits_per_cell() -> None:
    plain, _ = _decoders()
    with torch.no_grad():
        logits = plain(*_inputs())
    assert isinstance(logits, torch.Tensor) and logits.shape == (2, GRID.size, GRID.size)


def test_the_guess_leaves_the_logits_as_they_are_and_is_a_distribution_from_nav_alone() -> None:
    plain, guessing = _decoders()
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        out = guessing(bev, nav, hidden, mask)
        other_scene = guessing(torch.randn_like(bev), nav, torch.randn_like(hidden), mask)
        expected_logits = plain(bev, nav, hidden, mask)
    assert isinstance(out, FusionOutput) and out.referent is None
    torch.testing.assert_close(out.logits, expected_logits, rtol=0, atol=0)  # the paper's forward, unchanged
    assert out.guess.log_p.shape == (2, 1, 32 * 32) and out.guess.log_p.dtype == torch.float32
    torch.testing.assert_close(out.guess.log_p.exp().sum(-1), torch.ones(2, 1))
    torch.testing.assert_close(other_scene.guess.log_p, out.guess.log_p)  # [NAV] alone
    # by hand: a softmax of the linear map of the LayerNormed [NAV]
    normed = (nav - nav.mean(-1, keepdim=True)) / torch.sqrt(nav.var(-1, unbiased=False, keepdim=True) + 1e-5)
    with torch.no_grad():
        by_hand = torch.log_softmax(normed @ guessing.guess.weight.T + guessing.guess.bias, dim=-1)
    torch.testing.assert_close(out.guess.log_p[:, 0], by_hand, atol=1e-5, rtol=1e-5)


def test_the_guess_cells_are_the_centres_of_two_by_two_blocks_of_grid_cells() -> None:
    _, guessing = _decoders()
    fine = GRID.cell_centers()  # (G, G, 2)
    cells = guessing.guess.weight.new_zeros(32 * 32, 2)
    for i in range(32):
        for j in range(32):
            cells[i * 32 + j] = fine[2 * i : 2 * i + 2, 2 * j : 2 * j + 2].reshape(-1, 2).mean(0)
    torch.testing.assert_close(guessing.centres, cells)


def test_a_guess_without_its_grid_or_on_cells_that_do_not_divide_the_grid_is_refused() -> None:
    with pytest.raises(ValueError, match="grid_extent_m"):
        ConvFuserDecoder(8, 16, GRID.size, nav_guess=True)
    with pytest.raises(ValueError, match="guess_size 24"):
        ConvFuserDecoder(8, 16, GRID.size, nav_guess=True, guess_size=24, grid_extent_m=6.4, grid_cell_m=0.2)


def _naive_block_mean(x: torch.Tensor, s: int) -> torch.Tensor:
    """(B, C, G, G) -> (B, C, G / s, G / s): the mean of each s × s block, by loops."""
    b, c, g, _ = x.shape
    out = x.new_zeros(b, c, g // s, g // s)
    for i in range(g // s):
        for j in range(g // s):
            out[:, :, i, j] = x[:, :, s * i : s * i + s, s * j : s * j + s].mean(dim=(2, 3))
    return out


def _naive_bilinear_up(x: torch.Tensor, s: int) -> torch.Tensor:
    """(B, n, n) -> (B, n s, n s): fine cell i's centre at coarse coordinate (i + 0.5) / s − 0.5, clamped to the
    coarse centres, interpolated linearly along each axis from its two neighbours."""
    n = x.shape[-1]

    def weights(i: int) -> tuple[int, int, float]:
        u = min(max((i + 0.5) / s - 0.5, 0.0), n - 1.0)
        low = min(int(u), n - 2)
        return low, low + 1, u - low

    out = x.new_zeros(x.shape[0], n * s, n * s)
    for i in range(n * s):
        i0, i1, wi = weights(i)
        for j in range(n * s):
            j0, j1, wj = weights(j)
            top = (1 - wj) * x[:, i0, j0] + wj * x[:, i0, j1]
            bottom = (1 - wj) * x[:, i1, j0] + wj * x[:, i1, j1]
            out[:, i, j] = (1 - wi) * top + wi * bottom
    return out


def test_a_work_stride_decodes_the_block_means_on_the_coarse_grid_and_upsamples_the_logits_bilinearly() -> None:
    torch.manual_seed(0)
    strided = ConvFuserDecoder(8, 16, GRID.size, work_stride=2).eval()
    coarse = ConvFuserDecoder(8, 16, GRID.size // 2).eval()  # the paper's decoder built for a 32 × 32 grid
    coarse.load_state_dict(strided.state_dict())  # the same parameters: the stride adds none
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        logits = strided(bev, nav, hidden, mask)
        expected = _naive_bilinear_up(coarse(_naive_block_mean(bev, 2), nav, hidden, mask), 2)
    assert logits.shape == (2, GRID.size, GRID.size)
    torch.testing.assert_close(logits, expected, atol=1e-5, rtol=1e-5)


def test_a_work_stride_that_does_not_divide_the_grid_is_refused() -> None:
    for stride in (0, 3):
        with pytest.raises(ValueError, match=f"work_stride {stride}"):
            ConvFuserDecoder(8, 16, GRID.size, work_stride=stride)


def test_the_fused_referent_leaves_the_logits_as_they_are_and_maps_the_fusers_output_to_the_working_cells() -> None:
    torch.manual_seed(0)
    plain = ConvFuserDecoder(8, 16, GRID.size, work_stride=2).eval()
    locating = ConvFuserDecoder(
        8, 16, GRID.size, work_stride=2, fused_referent=True, grid_extent_m=6.4, grid_cell_m=0.2
    ).eval()
    missing, unexpected = locating.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and sorted(missing) == ["referent.bias", "referent.weight"]
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        out = locating(bev, nav, hidden, mask)
        expected_logits = plain(bev, nav, hidden, mask)
        fused = plain.fuser(torch.cat([_naive_block_mean(bev, 2), plain.nav_to_bev(nav)], dim=1))  # (2, 64, 32, 32)
        by_hand = torch.einsum("bcij,c->bij", fused, locating.referent.weight[0, :, 0, 0]) + locating.referent.bias
    assert isinstance(out, FusionOutput) and out.guess is None
    torch.testing.assert_close(out.logits, expected_logits, rtol=0, atol=0)  # the paper's forward, unchanged
    log_p = out.referent.log_p
    assert log_p.shape == (2, 1, 32 * 32) and log_p.dtype == torch.float32
    torch.testing.assert_close(log_p[:, 0], torch.log_softmax(by_hand.flatten(1), dim=-1), atol=1e-5, rtol=1e-5)
    fine = GRID.cell_centers()  # the working cells: 2 × 2 blocks of grid cells, row-major
    expected_cells = torch.stack(
        [fine[2 * i : 2 * i + 2, 2 * j : 2 * j + 2].reshape(-1, 2).mean(0) for i in range(32) for j in range(32)]
    )
    torch.testing.assert_close(out.referent.cells, expected_cells)


def test_a_fused_referent_without_its_grid_is_refused() -> None:
    with pytest.raises(ValueError, match="grid_extent_m"):
        ConvFuserDecoder(8, 16, GRID.size, fused_referent=True)


def test_normalize_bev_hands_the_fuser_f_bev_at_zero_mean_and_unit_variance_per_channel() -> None:
    torch.manual_seed(0)
    plain = ConvFuserDecoder(8, 16, GRID.size)
    normalizing = ConvFuserDecoder(8, 16, GRID.size, normalize_bev=True)
    missing, unexpected = normalizing.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and all(key.startswith("bev_norm.") for key in missing) and missing
    bev, nav, hidden, mask = _inputs()
    bev = 0.03 * bev + 0.5  # small and off-centre, as a BEV encoder's output at initialisation
    seen = {}
    for name, decoder in (("plain", plain), ("normalizing", normalizing)):
        decoder.fuser.register_forward_pre_hook(lambda module, args, name=name: seen.setdefault(name, args[0]))
        decoder(bev, nav, hidden, mask)
    torch.testing.assert_close(seen["plain"][:, :8], bev, rtol=0, atol=0)  # the paper's input, unchanged by default
    by_hand = (bev - bev.mean((0, 2, 3), keepdim=True)) / torch.sqrt(
        bev.var((0, 2, 3), unbiased=False, keepdim=True) + 1e-5
    )
    torch.testing.assert_close(seen["normalizing"][:, :8], by_hand, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(seen["normalizing"][:, 8:], seen["plain"][:, 8:])  # the NAV map as it was


def test_coordinates_hand_the_fuser_each_working_cells_position_from_the_agent() -> None:
    torch.manual_seed(0)
    placed = ConvFuserDecoder(8, 16, GRID.size, work_stride=2, coordinates=True, grid_extent_m=6.4, grid_cell_m=0.2)
    seen = {}
    placed.fuser.register_forward_pre_hook(lambda module, args: seen.setdefault("input", args[0]))
    placed(*_inputs())
    coordinates = seen["input"][:, 8 + placed.nav_to_bev.channels :]  # after F_BEV and the NAV map
    assert coordinates.shape == (2, 5, 32, 32) and torch.equal(coordinates[0], coordinates[1])
    centres = GRID.cell_centers()  # (G, G, 2) metres; a working cell is the mean of a 2 × 2 block
    i, j = 5, 27
    x, y = centres[2 * i : 2 * i + 2, 2 * j : 2 * j + 2].reshape(-1, 2).mean(0) / GRID.extent_m
    r = torch.hypot(x, y)
    expected = torch.stack([x, y, r, x / r, y / r])  # x, y, r over the extent, cos and sin of the bearing
    torch.testing.assert_close(coordinates[0, :, i, j], expected, atol=1e-6, rtol=1e-6)
    with pytest.raises(ValueError, match="grid_extent_m"):
        ConvFuserDecoder(8, 16, GRID.size, coordinates=True)

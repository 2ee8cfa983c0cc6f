"""fusion=xattn: the cells read the instruction's token states, and only the unpadded ones."""

from __future__ import annotations

import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.models.fusion.cell_coordinates import coordinate_channels
from beacon.models.fusion.xattn import CrossAttentionFusion

GRID = BEVGrid(6.4, 0.2)  # G = 64, worked at 32 and upsampled


def _fusion() -> CrossAttentionFusion:
    torch.manual_seed(0)
    return CrossAttentionFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m).eval()


def _inputs():
    torch.manual_seed(1)
    bev, nav, hidden = torch.randn(2, 8, 64, 64), torch.randn(2, 16), torch.randn(2, 6, 16)
    mask = torch.tensor([[1, 1, 1, 1, 0, 0], [1, 1, 1, 1, 1, 1]], dtype=torch.bool)
    return bev, nav, hidden, mask


def test_padded_token_states_change_nothing() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion(), _inputs()
    changed = hidden.clone()
    changed[0, 4:] = 100.0 * torch.randn(2, 16)
    with torch.no_grad():
        assert torch.allclose(fusion(bev, nav, hidden, mask), fusion(bev, nav, changed, mask), atol=1e-5)


def test_an_instruction_token_changes_the_map_of_its_sample_only() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion(), _inputs()
    changed = hidden.clone()
    changed[0, 1] = torch.randn(16)
    with torch.no_grad():
        before, after = fusion(bev, nav, hidden, mask), fusion(bev, nav, changed, mask)
    assert after.shape == (2, 64, 64)
    assert (after[0] - before[0]).abs().max() > 1e-4
    assert torch.allclose(after[1], before[1], atol=1e-6)


def test_coordinate_channels_match_the_cell_centres_at_full_resolution() -> None:
    coords = coordinate_channels(GRID, GRID.size)
    i, j = 5, 40
    x, y = GRID.cell_to_xy(torch.tensor([i, j])).tolist()
    expected = torch.tensor([x, y, (x * x + y * y) ** 0.5, 0.0, 0.0]) / GRID.extent_m
    r = (x * x + y * y) ** 0.5
    expected[3], expected[4] = x / r, y / r
    assert torch.allclose(coords[:, i, j], expected, atol=1e-6)


def test_a_work_size_that_does_not_divide_the_grid_is_refused() -> None:
    with pytest.raises(ValueError, match="must divide"):
        CrossAttentionFusion(8, 16, 64, 6.4, 0.2, work_size=24)

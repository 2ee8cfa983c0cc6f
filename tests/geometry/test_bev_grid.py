"""BEVGrid against docs/geometry.md, worked by hand."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from beacon.geometry import BEVGrid


def test_paper_scale_size() -> None:
    assert BEVGrid(6.4, 0.1).size == 128
    assert BEVGrid(6.4, 0.2).size == 64


def test_rejects_fractional_cell_counts_and_bad_values() -> None:
    with pytest.raises(ValueError, match="whole number"):
        BEVGrid(1.0, 0.3)
    with pytest.raises(ValueError, match="positive"):
        BEVGrid(-1.0, 0.1)


def test_cell_centres_by_hand() -> None:
    grid = BEVGrid(1.0, 0.25)  # G = 8, exact in binary
    assert grid.size == 8
    centres = grid.cell_centers()
    assert centres.shape == (8, 8, 2)
    assert centres[0, 0].tolist() == [0.875, 0.875]  # forward-left corner
    assert centres[7, 7].tolist() == [-0.875, -0.875]  # back-right corner
    assert centres[0, 7].tolist() == [0.875, -0.875]  # forward-right: last column is the agent's right
    assert grid.cell_to_xy(torch.tensor([3, 4])).tolist() == [0.125, -0.125]


def test_forward_is_up_and_left_is_left() -> None:
    grid = BEVGrid(1.0, 0.25)
    ahead, behind = grid.xy_to_cell(torch.tensor([[0.9, 0.0], [-0.9, 0.0]]))
    assert ahead[0] < behind[0]  # forward -> smaller row (top of the image)
    left, right = grid.xy_to_cell(torch.tensor([[0.0, 0.9], [0.0, -0.9]]))
    assert left[1] < right[1]  # left -> smaller column


def test_half_open_bounds() -> None:
    grid = BEVGrid(1.0, 0.25)
    xy = torch.tensor([[1.0, 0.0], [-1.0, 0.0], [0.75, 0.0], [0.0, -1.0], [0.0, 1.0], [-1.25, 0.0]])
    assert grid.in_bounds(xy).tolist() == [False, True, True, True, False, False]
    ij = grid.xy_to_cell(xy)
    assert ij[1, 0] == 7  # x = −extent is in the last row
    assert ij[2, 0] == 0  # cell 0 spans [0.75, 1.0)
    assert ij[3, 1] == 7


@given(st.floats(-6.4, 6.39, allow_nan=False), st.floats(-6.4, 6.39, allow_nan=False))
def test_points_fall_in_the_cell_whose_centre_is_nearest(x: float, y: float) -> None:
    grid = BEVGrid(6.4, 0.2)
    xy = torch.tensor([x, y], dtype=torch.float64)
    ij = grid.xy_to_cell(xy)
    if not bool(grid.cell_in_bounds(ij)):  # only a float rounding at the −extent border may leave the grid
        assert min(x, y) < -6.4 + 1e-6
        return
    centre = grid.cell_to_xy(ij).double()
    assert (centre - xy).abs().max() <= 0.1 + 1e-6  # half a cell, up to float32 rounding


def test_cell_round_trip() -> None:
    grid = BEVGrid(6.4, 0.1)
    ij = torch.stack(torch.meshgrid(torch.arange(128), torch.arange(128), indexing="ij"), -1)
    assert torch.equal(grid.xy_to_cell(grid.cell_to_xy(ij)), ij)

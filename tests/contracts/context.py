"""Run-time values the model builder fills in, fixed for the contract tests."""

from __future__ import annotations

from beacon.geometry import BEVGrid

GRID = BEVGrid(3.2, 0.2)  # G = 32
NAV_DIM = 32
BEV_CHANNELS = 8
IMAGE_CHANNELS = 12  # a gate's inputs
GEOMETRY_CHANNELS = 6


def values() -> dict:
    """What the model builder would fill in; ``pos3d`` and ``fusion`` are the defaults' components."""
    from beacon.models.fusion.convfuser import ConvFuserDecoder
    from beacon.models.pos3d.mlp import MLPPositionEncoding3D

    return {
        "nav_dim": NAV_DIM,
        "bev_channels": BEV_CHANNELS,
        "image_channels": IMAGE_CHANNELS,
        "geometry_channels": GEOMETRY_CHANNELS,
        "scatter_backend": "torch",
        "grid_extent_m": GRID.extent_m,
        "grid_cell_m": GRID.cell_m,
        "grid_size": GRID.size,
        "pos3d": MLPPositionEncoding3D(128),
        "fusion": ConvFuserDecoder(BEV_CHANNELS, NAV_DIM, GRID.size),
    }

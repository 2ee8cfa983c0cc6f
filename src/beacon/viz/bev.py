"""Drawing on the BEV grid in the picture convention of docs/geometry.md: forward up, the agent's left on the left."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from beacon.geometry import BEVGrid

# name -> (matplotlib marker, colour, size)
MARKERS = {
    "target": ("*", "red", 220),
    "prediction": ("X", "deepskyblue", 140),
    "counterfactual": ("*", "magenta", 160),
    "pedestrian": ("o", "orange", 90),
}


def to_pixels(xy: np.ndarray, grid: BEVGrid) -> np.ndarray:
    """(N, 2) agent-frame metres -> (N, 2) continuous (column, row) image coordinates of the BEV picture."""
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    return np.stack([(grid.extent_m - xy[:, 1]) / grid.cell_m - 0.5, (grid.extent_m - xy[:, 0]) / grid.cell_m - 0.5], 1)


def draw_bev(
    ax,
    grid: BEVGrid,
    traversable: np.ndarray,
    region: np.ndarray | None = None,
    heatmap: np.ndarray | None = None,
    points: dict[str, Sequence] | None = None,
    heatmap_threshold: float | None = None,
) -> None:
    """Traversable map (light = free), optional heatmap (hot colours), region mask (green) and named points."""
    ax.imshow(np.where(traversable, 0.92, 0.35), cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    if heatmap is not None:
        shown = np.ma.masked_less(heatmap, heatmap_threshold) if heatmap_threshold is not None else heatmap
        ax.imshow(
            shown, cmap="inferno", alpha=0.65, interpolation="nearest", vmin=0, vmax=max(float(heatmap.max()), 1e-6)
        )
    if region is not None:
        overlay = np.zeros((*region.shape, 4))
        overlay[region] = (0.1, 0.8, 0.2, 0.45)
        ax.imshow(overlay, interpolation="nearest")
    centre = to_pixels(np.zeros((1, 2)), grid)[0]
    ax.scatter([centre[0]], [centre[1]], marker="^", s=120, c="royalblue", edgecolors="white", label="agent")
    for name, xy in (points or {}).items():
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(xy) == 0:
            continue
        marker, colour, size = MARKERS.get(name, ("o", "black", 60))
        pixels = to_pixels(xy, grid)
        ax.scatter(pixels[:, 0], pixels[:, 1], marker=marker, s=size, c=colour, edgecolors="black", label=name)
    ax.set_xlim(-0.5, grid.size - 0.5)
    ax.set_ylim(grid.size - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xlabel(f"±{grid.extent_m} m, {grid.cell_m} m cells (forward up)")

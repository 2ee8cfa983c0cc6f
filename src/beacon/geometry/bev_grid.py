"""The ego-centric bird's-eye-view grid (docs/geometry.md).

The grid covers x, y ∈ [−extent, +extent) in the agent frame (x forward, y left). Cell (i, j) has its centre at
x = extent − (i + 0.5)·cell, y = extent − (j + 0.5)·cell, so row 0 is the far front edge and column 0 the far
left edge: drawn as an image, forward is up and the agent's left is on the left.

Cell membership is half-open in the direction of the covered interval: cell i spans
x ∈ [extent − (i + 1)·cell, extent − i·cell). So x = −extent falls in the last row and x = +extent is outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class BEVGrid:
    """A square BEV grid of ``size × size`` cells of ``cell_m`` metres centred on the agent."""

    extent_m: float = 6.4
    cell_m: float = 0.1

    def __post_init__(self) -> None:
        if self.extent_m <= 0 or self.cell_m <= 0:
            raise ValueError(f"BEVGrid needs positive extent and cell, got {self.extent_m}, {self.cell_m}")
        cells = 2.0 * self.extent_m / self.cell_m
        if abs(cells - round(cells)) > 1e-6 * max(1.0, cells):
            raise ValueError(
                f"2·extent / cell must be a whole number of cells, got 2·{self.extent_m} / {self.cell_m} = {cells}"
            )

    @property
    def size(self) -> int:
        """G, the number of cells along each axis."""
        return round(2.0 * self.extent_m / self.cell_m)

    def xy_to_cell(self, xy: torch.Tensor) -> torch.Tensor:
        """(..., 2) agent-frame metres -> (..., 2) long (i, j). Out-of-grid points give indices outside [0, G)."""
        # i = ceil((extent − x) / cell) − 1 makes cell i the half-open interval [extent−(i+1)·cell, extent−i·cell).
        ij = torch.ceil((self.extent_m - xy) / self.cell_m) - 1
        return ij.long()

    def cell_to_xy(self, ij: torch.Tensor) -> torch.Tensor:
        """(..., 2) integer (i, j) -> (..., 2) float cell centres in metres."""
        return self.extent_m - (ij.to(torch.get_default_dtype()) + 0.5) * self.cell_m

    def in_bounds(self, xy: torch.Tensor) -> torch.Tensor:
        """(..., 2) metres -> (...) bool: inside [−extent, +extent) on both axes.

        Defined through :meth:`xy_to_cell`, so a point is in bounds exactly when its cell index is valid,
        also where floating-point rounding decides a point on the border.
        """
        return self.cell_in_bounds(self.xy_to_cell(xy))

    def cell_in_bounds(self, ij: torch.Tensor) -> torch.Tensor:
        """(..., 2) integer (i, j) -> (...) bool: both indices in [0, G)."""
        return ((ij >= 0) & (ij < self.size)).all(dim=-1)

    def cell_centers(self) -> torch.Tensor:
        """(G, G, 2) cell centres; ``cell_centers()[i, j] == cell_to_xy((i, j))``."""
        index = torch.arange(self.size)
        ij = torch.stack(torch.meshgrid(index, index, indexing="ij"), dim=-1)
        return self.cell_to_xy(ij)

    def flat_index(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, 2) metres -> (flat (N,) long index i·G + j, valid (N,) bool). Invalid entries hold 0."""
        ij = self.xy_to_cell(xy)
        valid = self.cell_in_bounds(ij)
        flat = ij[..., 0] * self.size + ij[..., 1]
        return torch.where(valid, flat, torch.zeros_like(flat)), valid

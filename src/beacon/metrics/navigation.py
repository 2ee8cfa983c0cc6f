"""The navigation metrics exactly as docs/metrics.md defines them, and a torchmetrics ``Metric`` that gathers them
across ranks.

For each sample, p is the predicted point (the argmax cell centre or the regressed point) and p* the target; the
target cell is snapped to its nearest traversable cell if it is not traversable itself.
- ``geo_acc@t``: p lies in a traversable cell and the geodesic distance from p*'s cell to p's cell is ≤ t.
- ``euc_acc@t``: ‖p − p*‖₂ ≤ t.
- ``sir``: p lies in a non-traversable cell or outside the grid.
- ``geo_acc_snap@t``: geo_acc after moving p to its nearest traversable cell (a diagnostic upper bound).
All in percent; ``*_mean`` averages over the thresholds. Geodesic distances are between cell centres on the
8-connected grid (``beacon.geometry.geodesic_distance``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torchmetrics import Metric

from beacon.geometry import BEVGrid, geodesic_distance

THRESHOLDS = (0.5, 1.0, 1.5)
PROTOCOL_VERSION = "beacon-nav-metrics-1"


def _nearest_traversable(traversable: np.ndarray, cell: np.ndarray) -> np.ndarray:
    free = np.argwhere(traversable)
    if len(free) == 0:
        return cell
    return free[int(np.argmin(((free - cell) ** 2).sum(axis=1)))]


def target_fields(target_xy: torch.Tensor, maps: np.ndarray, grid: BEVGrid) -> np.ndarray:
    """(N, G, G) geodesic distance (m) from each target's cell (its nearest traversable cell when the target's own
    cell is not traversable) on its map; target_xy (N, 2) metres, maps (N, G, G) bool."""
    n = target_xy.shape[0]
    if n == 0:
        return np.zeros((0, grid.size, grid.size))
    target_cell = np.clip(grid.xy_to_cell(target_xy.double()).numpy(), 0, grid.size - 1)
    sources = np.stack(
        [
            target_cell[k] if maps[k][tuple(target_cell[k])] else _nearest_traversable(maps[k], target_cell[k])
            for k in range(n)
        ]
    )
    return geodesic_distance(maps, sources, grid.cell_m).numpy()


def per_sample(
    pred_xy: torch.Tensor,
    target_xy: torch.Tensor,
    traversable: torch.Tensor,
    grid: BEVGrid,
    thresholds: Sequence[float] = THRESHOLDS,
) -> dict[str, np.ndarray]:
    """Per-sample hits (bool arrays, N each) for every metric key; see the module docstring."""
    pred = pred_xy.detach().double().cpu()
    target = target_xy.detach().double().cpu()
    maps = traversable.detach().cpu().numpy().astype(bool)
    n = pred.shape[0]
    pred_cell = grid.xy_to_cell(pred).numpy()
    inside = grid.cell_in_bounds(torch.from_numpy(pred_cell)).numpy()
    fields = target_fields(target, maps, grid)
    clipped = np.clip(pred_cell, 0, grid.size - 1)
    on_free = inside & maps[np.arange(n), clipped[:, 0], clipped[:, 1]]
    geo = np.where(on_free, fields[np.arange(n), clipped[:, 0], clipped[:, 1]], np.inf)
    snapped = np.stack([_nearest_traversable(maps[k], clipped[k]) for k in range(n)]) if n else clipped
    geo_snap = fields[np.arange(n), snapped[:, 0], snapped[:, 1]] if n else np.zeros(0)
    euclid = torch.linalg.vector_norm(pred - target, dim=1).numpy()
    hits: dict[str, np.ndarray] = {"sir": ~on_free}
    for t in thresholds:
        hits[f"geo_acc@{t}"] = geo <= t + 1e-6
        hits[f"euc_acc@{t}"] = euclid <= t + 1e-9
        hits[f"geo_acc_snap@{t}"] = geo_snap <= t + 1e-6
    return hits


def summarise(hits: dict[str, np.ndarray], thresholds: Sequence[float] = THRESHOLDS) -> dict[str, float]:
    """Percentages of per-sample hits, the threshold means, and the sample count."""
    out = {key: float(100.0 * value.mean()) if len(value) else float("nan") for key, value in hits.items()}
    for name in ("geo_acc", "euc_acc", "geo_acc_snap"):
        out[f"{name}_mean"] = float(np.mean([out[f"{name}@{t}"] for t in thresholds]))
    out["count"] = len(hits["sir"])
    return out


def score_points(
    pred_xy: torch.Tensor,
    target_xy: torch.Tensor,
    traversable: torch.Tensor,
    grid: BEVGrid,
    thresholds: Sequence[float] = THRESHOLDS,
) -> dict[str, float]:
    """pred_xy (N, 2), target_xy (N, 2) agent-frame metres, traversable (N, G, G) bool -> metrics in percent."""
    return summarise(per_sample(pred_xy, target_xy, traversable, grid, thresholds), thresholds)


def bootstrap_ci(hits: np.ndarray, resamples: int = 1000, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap confidence interval (percent) of the mean of per-sample values."""
    values = np.asarray(hits, dtype=np.float64)
    if len(values) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, len(values), (resamples, len(values)))].mean(axis=1) * 100.0
    alpha = (1.0 - level) / 2.0
    return float(np.quantile(means, alpha)), float(np.quantile(means, 1.0 - alpha))


class NavigationMetric(Metric):
    """Accumulates predictions over batches and DDP ranks (torchmetrics' ``cat`` reduction) and computes
    :func:`score_points` on all of them.

    Pass each sample's ``index`` in its split (the batch's ``index``): under DDP the distributed sampler pads the
    last shard with repeated samples, and ``compute`` then counts every index once. Without ``index`` every
    update is counted as given.
    """

    full_state_update = False

    def __init__(self, grid_extent_m: float, grid_cell_m: float, thresholds: Sequence[float] = THRESHOLDS) -> None:
        super().__init__()
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.thresholds = tuple(thresholds)
        for name in ("pred", "target", "traversable", "index"):
            self.add_state(name, default=[], dist_reduce_fx="cat")

    def update(
        self,
        pred_xy: torch.Tensor,
        target_xy: torch.Tensor,
        traversable: torch.Tensor,
        index: torch.Tensor | None = None,
    ) -> None:
        """pred_xy, target_xy (B, 2); traversable (B, G, G); index (B,) int64 or None."""
        if index is None:
            index = torch.full((len(pred_xy),), -1, dtype=torch.int64, device=pred_xy.device)
        self.pred.append(pred_xy.detach().float())
        self.target.append(target_xy.detach().float())
        self.traversable.append(traversable.detach().bool())
        self.index.append(index.detach().long())

    def compute(self) -> dict[str, float]:
        def cat(state):
            return torch.cat(state) if isinstance(state, list) else state

        pred, target, traversable, index = (cat(s) for s in (self.pred, self.target, self.traversable, self.index))
        keep = torch.ones(len(index), dtype=torch.bool, device=index.device)
        indexed = index >= 0
        if indexed.any():
            order = torch.argsort(index, stable=True)
            first = torch.ones(len(index), dtype=torch.bool, device=index.device)
            first[1:] = index[order][1:] != index[order][:-1]
            keep[order] = first | ~indexed[order]
        return score_points(pred[keep], target[keep], traversable[keep], self.grid, self.thresholds)

"""The picture in docs/metrics.md: a prediction behind a wall is Euclidean-close but geodesically far.

python experiments/figures/metrics_geodesic.py docs/images/metrics_geodesic.png
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from beacon.geometry import BEVGrid, geodesic_distance
from beacon.geometry.geodesic import descend
from beacon.metrics.navigation import per_sample

GRID = BEVGrid(2.0, 0.25)  # G = 16


def main(out: str) -> None:
    free = np.ones((16, 16), dtype=bool)
    free[0:12, 8] = False  # a wall with a gap near the bottom
    free[3:5, 2:5] = False  # a piece of furniture
    target_cell, pred_cell = (5, 5), (5, 11)
    centre = GRID.cell_to_xy(torch.tensor([target_cell, pred_cell])).double()
    hits = per_sample(centre[1:], centre[:1], torch.from_numpy(free[None]), GRID)
    field = geodesic_distance(free, np.array(target_cell), GRID.cell_m).numpy()
    path = np.array(descend(field, pred_cell))
    fig, ax = plt.subplots(figsize=(5.4, 5.4))
    ax.imshow(np.where(free, np.minimum(field, 6.0), np.nan), cmap="viridis", interpolation="nearest")
    ax.imshow(np.where(free, np.nan, 0.0), cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    ax.plot(path[:, 1], path[:, 0], "w-", lw=2, label=f"geodesic {field[pred_cell]:.2f} m")
    ax.plot(
        [target_cell[1], pred_cell[1]],
        [target_cell[0], pred_cell[0]],
        "r--",
        lw=2,
        label=f"Euclidean {np.linalg.norm(np.subtract(pred_cell, target_cell)) * GRID.cell_m:.2f} m",
    )
    ax.scatter([target_cell[1]], [target_cell[0]], marker="*", s=260, c="red", edgecolors="black", label="target p*")
    ax.scatter(
        [pred_cell[1]], [pred_cell[0]], marker="X", s=160, c="deepskyblue", edgecolors="black", label="prediction p"
    )
    verdict = ", ".join(
        f"{name}@1.5 {'hit' if hits[key][0] else 'miss'}"
        for name, key in (("EucAcc", "euc_acc@1.5"), ("GeoAcc", "geo_acc@1.5"))
    )
    ax.set_title(f"geodesic distance from the target (colour)\n{verdict}", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/images/metrics_geodesic.png")

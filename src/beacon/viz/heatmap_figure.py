"""A prediction as a picture (the paper's Figure 4 layout): the four views with the predicted and target points
projected where visible; the BEV heatmap thresholded at 0.40 over the traversable map with the target region."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beacon.geometry import BEVGrid

HEATMAP_THRESHOLD = 0.40


def render_prediction(
    sample: dict, pred_xy: np.ndarray, probability: np.ndarray | None, path: str | Path, title: str = ""
) -> Path:
    """sample from ``open_split``; pred_xy (2,) metres; probability (G, G) in [0, 1] or None (point heads)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beacon.viz.bev import draw_bev
    from beacon.viz.views import draw_views

    grid = BEVGrid(sample["grid_extent_m"], sample["grid_cell_m"])
    fig = plt.figure(figsize=(13, 7.2))
    views = [fig.add_subplot(2, 4, k + 1) for k in range(4)]
    bev = fig.add_subplot(2, 4, (6, 7))
    points = {"target": sample["target_xy"][None], "prediction": np.asarray(pred_xy)[None]}
    draw_views(views, sample["rgb"], sample["intrinsics"], sample["cam_to_agent"], points)
    draw_bev(
        bev,
        grid,
        sample["traversable"],
        region=sample["region_mask"],
        heatmap=probability,
        heatmap_threshold=HEATMAP_THRESHOLD,
        points=points,
    )
    bev.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    status = "occluded" if sample["occluded"] else "visible"
    fig.suptitle(f"“{sample['instruction']}” — target {status}   {title}\n{sample['sample_id']}", fontsize=11)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return path

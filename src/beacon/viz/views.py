"""Drawing the rig's views with agent-frame floor points projected where a view sees them."""

from __future__ import annotations

import numpy as np
import torch

from beacon.geometry import VIEW_NAMES, project_points


def draw_views(
    axes, rgb: np.ndarray, intrinsics: np.ndarray, cam_to_agent: np.ndarray, points: dict[str, np.ndarray] | None = None
) -> None:
    """rgb (V, H, W, 3); each named (N, 2) floor point set (z = 0) is marked in every view it projects into."""
    from beacon.viz.bev import MARKERS

    views, height, width = rgb.shape[:3]
    for v in range(views):
        axes[v].imshow(rgb[v])
        axes[v].set_title(VIEW_NAMES[v] if views == len(VIEW_NAMES) else f"view {v}")
        axes[v].set_xticks([])
        axes[v].set_yticks([])
    for name, xy in (points or {}).items():
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(xy) == 0:
            continue
        floor = torch.from_numpy(np.concatenate([xy, np.zeros((len(xy), 1))], axis=1))
        uv, z = project_points(
            floor, torch.as_tensor(intrinsics, dtype=torch.float64), torch.as_tensor(cam_to_agent, dtype=torch.float64)
        )
        marker, colour, size = MARKERS.get(name, ("o", "black", 60))
        for v in range(views):
            inside = (
                (z[v] > 0) & (uv[v, :, 0] >= 0) & (uv[v, :, 0] < width) & (uv[v, :, 1] >= 0) & (uv[v, :, 1] < height)
            )
            if inside.any():
                axes[v].scatter(uv[v, inside, 0], uv[v, inside, 1], marker=marker, s=size, c=colour, edgecolors="black")

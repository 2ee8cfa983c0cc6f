"""``baseline=visible_floor_oracle``: the visible floor pixel (in any view) whose floor point is closest to the
target, scored through the image-space protocol — the ceiling of any method that must point at a visible pixel, so
its gap to 100% on the occluded subset is what occlusion costs image-space methods. The other reference predictors
(``straight_ahead``, ``random_traversable``) are chance predictors: :mod:`beacon.metrics.chance`.
"""

from __future__ import annotations

import numpy as np
import torch

from beacon.baselines.image_space import ImagePoint
from beacon.geometry import unproject_depth

FLOOR_TOLERANCE_M = 0.1  # a pixel is floor when its 3D point lies within this height of the ground plane


def visible_floor_oracle(sample: dict) -> list[ImagePoint]:
    """The visible floor pixel nearest the target as one candidate (none when no floor is visible)."""
    depth = torch.as_tensor(sample["depth"], dtype=torch.float64)
    points = unproject_depth(
        depth,
        torch.as_tensor(sample["intrinsics"], dtype=torch.float64),
        torch.as_tensor(sample["cam_to_agent"], dtype=torch.float64),
    )  # (V, H, W, 3)
    floor = (depth > 0) & (points[..., 2].abs() <= FLOOR_TOLERANCE_M)
    if not bool(floor.any()):
        return []
    distance = torch.linalg.vector_norm(points[..., :2] - torch.as_tensor(sample["target_xy"]).double(), dim=-1)
    distance[~floor] = torch.inf
    view, row, col = np.unravel_index(int(torch.argmin(distance)), tuple(depth.shape))
    _, height, width = depth.shape
    return [ImagePoint(int(view), (col + 0.5) / width, (row + 0.5) / height)]

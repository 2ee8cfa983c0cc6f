"""Reference predictors that run here, each a row of Table I on the embedded benchmark:

- ``straight_ahead``: the floor point straight ahead at the training split's median target distance;
- ``visible_floor_oracle``: the visible floor pixel (in any view) whose floor point is closest to the target,
  scored through the image-space protocol — the ceiling of any method that must point at a visible pixel, so its
  gap to 100% on the occluded subset is what occlusion costs image-space methods;
- ``random_traversable``: a uniformly random traversable cell of the sample's map (seeded): a sanity floor.
"""

from __future__ import annotations

import numpy as np
import torch

from beacon.baselines.image_space import ImagePoint
from beacon.geometry import BEVGrid, unproject_depth

FLOOR_TOLERANCE_M = 0.1  # a pixel is floor when its 3D point lies within this height of the ground plane


def median_train_distance(train_records: list[dict]) -> float:
    """Median target distance (m) over the train split's records (from the manifest, no chunk read)."""
    if not train_records:
        raise ValueError("the train split has no records")
    return float(np.median([r["distance_m"] for r in train_records]))


def straight_ahead(count: int, distance_m: float) -> np.ndarray:
    """(count, 2): the point (distance_m, 0) for every sample."""
    return np.tile(np.array([[distance_m, 0.0]]), (count, 1))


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


def random_traversable(traversable: np.ndarray, grid: BEVGrid, rng: np.random.Generator) -> np.ndarray:
    """The centre of a uniformly random traversable cell of a (G, G) map (the grid centre when there is none)."""
    free = np.argwhere(traversable)
    if len(free) == 0:
        return np.zeros(2)
    cell = free[rng.integers(len(free))]
    return grid.cell_to_xy(torch.as_tensor(cell)).double().numpy()

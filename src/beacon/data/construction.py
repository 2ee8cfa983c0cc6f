"""The paper's data construction (§V-A), written against the simulator protocol and nothing else.

For one group of episodes sharing a start pose: render the 4 views once; for each episode apply the filters
(target outside ±extent, target needing exploration beyond the local area — approximated by a horizontal ray
cast at ``ray_height_m`` against static structure — and height changes over 0.5 m), flag occlusion by the
depth-consistency test, build the geodesic region supervision R(p*) on a traversability estimate aggregated from
depth rendered along the episodes' windows of poses near their targets (``region_source="oracle"`` uses the
simulator's map instead), and derive the Stage-1 answer. The oracle traversable map is kept for metrics.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import binary_dilation

from beacon.data.stage1 import answer
from beacon.data.validate import sanitise_depth
from beacon.geometry import BEVGrid, geodesic_distance, project_points, unproject_depth
from beacon.sim.procedural.catalogue import CATEGORIES
from beacon.sim.protocol import Episode, Observation, Pose, Simulator

OCCLUDER_CLASSES = ("wall", "furniture", "pedestrian")
#: What a stored ``category`` map numbers: a pixel's value k ≥ 1 is CATEGORY_NAMES[k − 1]; 0 is anything else
#: (floor, wall, ceiling, a pedestrian, nothing, or every pixel of a simulator that reports no categories).
CATEGORY_NAMES = tuple(category.name for category in CATEGORIES)


@dataclass(frozen=True)
class ConstructionConfig:
    """Knobs of the construction pipeline (defaults follow the paper where it gives a number)."""

    grid: BEVGrid = BEVGrid(6.4, 0.2)
    region_radius_m: float = 1.0
    region_source: str = "estimate"  # "estimate" (depth along the window) or "oracle"
    occlusion_margin_m: float = 0.1
    max_height_change_m: float = 0.5
    exploration_margin_m: float = 0.3
    ray_height_m: float = 2.2
    window_image_size: int = 24
    floor_tolerance_m: float = 0.1
    obstacle_max_height_m: float = 1.9
    agent_radius_m: float = 0.18
    snap_radius_m: float = 0.5
    d_range_m: float = 2.4

    def __post_init__(self) -> None:
        if self.region_source not in ("estimate", "oracle"):
            raise ValueError(f"region_source must be 'estimate' or 'oracle', got {self.region_source!r}")


@dataclass
class ConstructedObservation:
    """One observation with its instruction records, their region masks, the oracle traversable map, the
    pedestrians seen and each pixel's furniture category."""

    observation: Observation
    traversable: np.ndarray
    records: list[dict]
    region_masks: list[np.ndarray]
    pedestrians_xy: list[list[float]]
    categories: np.ndarray  # (V, H, W) uint8, see category_map
    invalid_depth: int = 0  # depth values (NaN, inf, negative) of the observation and its window set to 0


def _depth_at(depth: np.ndarray, u: float, v: float) -> float:
    """Bilinear z-depth at continuous image coordinates (u, v) of one view (H, W); invalid (0) pixels count as
    infinitely far. Interpolating matters at a distance, where one pixel of grazing floor spans decimetres."""
    height, width = depth.shape
    x, y = u - 0.5, v - 0.5  # pixel centres sit at integer + 0.5
    c0, r0 = math.floor(x), math.floor(y)
    fx, fy = x - c0, y - r0
    total = 0.0
    for dr, dc, weight in ((0, 0, (1 - fy) * (1 - fx)), (0, 1, (1 - fy) * fx), (1, 0, fy * (1 - fx)), (1, 1, fy * fx)):
        r, c = min(max(r0 + dr, 0), height - 1), min(max(c0 + dc, 0), width - 1)
        value = float(depth[r, c])
        if weight > 0 and value <= 0:
            return math.inf
        total += weight * value
    return total


def occlusion_test(target_xy: np.ndarray, observation: Observation, margin_m: float = 0.1) -> tuple[bool, str]:
    """Depth-consistency occlusion flag of a floor-level agent-frame target, and its cause.

    The target is visible in a view when it projects inside the image in front of the camera with projected depth
    ≤ rendered depth + margin, the rendered depth read bilinearly at the projection (invalid depth hides
    nothing); occluded when visible in no view. Cause: the class of what the first view with the target in its
    field of view sees at that pixel ("wall", "furniture", "pedestrian", "other"); "out_of_view" when no view has
    it in its field of view; "" when visible.
    """
    point = torch.tensor([[float(target_xy[0]), float(target_xy[1]), 0.0]], dtype=torch.float64)
    uv, z = project_points(point, torch.as_tensor(observation.intrinsics), torch.as_tensor(observation.cam_to_agent))
    views, height, width = observation.depth.shape
    cause = "out_of_view"
    for v in range(views):
        u, row = float(uv[v, 0, 0]), float(uv[v, 0, 1])
        if float(z[v, 0]) <= 1e-6 or not (0 <= u < width and 0 <= row < height):
            continue
        if float(z[v, 0]) <= _depth_at(observation.depth[v], u, row) + margin_m:
            return False, ""
        if cause == "out_of_view":
            instance = observation.instance[v, int(row), int(u)] if observation.instance is not None else -1
            seen = observation.instance_classes.get(int(instance), "other")
            cause = seen if seen in OCCLUDER_CLASSES else "other"
    return True, cause


def _to_agent(start: Pose, points: list | None) -> list[list[float]] | None:
    """World-frame [[x, y], ...] (or None) -> the same points in the start pose's agent frame."""
    if points is None:
        return None
    return start.world_to_agent(np.asarray(points, dtype=np.float64).reshape(-1, 2)).tolist()


def traversability_estimate(
    views: list[tuple[Observation, Pose]], reference: Pose, config: ConstructionConfig
) -> np.ndarray:
    """(G, G) bool: floor seen by some depth pixel and not within the agent radius of a seen obstacle, in the
    agent frame of ``reference``; aggregated over observations at several poses. The observations of one image
    size and rig (an episode window's) are unprojected together."""
    grid = config.grid
    free = np.zeros(grid.size * grid.size, dtype=bool)
    blocked = np.zeros(grid.size * grid.size, dtype=bool)
    for group in _same_rig(views):
        depth = torch.as_tensor(np.stack([observation.depth for observation, _ in group]))  # (K, V, H, W)
        first = group[0][0]
        points = unproject_depth(
            depth,
            torch.as_tensor(first.intrinsics).expand(len(group), *first.intrinsics.shape),
            torch.as_tensor(first.cam_to_agent).expand(len(group), *first.cam_to_agent.shape),
        )
        height = points[..., 2].double()  # compared as the float64 points are below
        on_floor = height.abs() <= config.floor_tolerance_m
        obstacle = (height > config.floor_tolerance_m) & (height <= config.obstacle_max_height_m)
        counted = (depth > 0) & (on_floor | obstacle)  # the points that can mark a cell (ceilings cannot)
        points = points[counted].numpy().astype(np.float64)  # (P, 3), observation after observation
        floor_point = on_floor[counted].numpy()  # (P,): the rest of the counted points are obstacles
        ends = np.cumsum(counted.flatten(1).sum(dim=1).numpy())[:-1]  # where each observation's points end
        per_pose = np.split(points[:, :2], ends)
        world = np.concatenate([pose.agent_to_world(xy) for xy, (_, pose) in zip(per_pose, group, strict=True)])
        xy = reference.world_to_agent(world)
        flat, valid = grid.flat_index(torch.from_numpy(xy))
        flat, valid = flat.numpy(), valid.numpy()
        free[flat[valid & floor_point]] = True
        blocked[flat[valid & ~floor_point]] = True
    radius = math.ceil(config.agent_radius_m / grid.cell_m - 1e-9)
    offsets = np.arange(-radius, radius + 1)
    disk = (offsets[:, None] ** 2 + offsets[None, :] ** 2) <= radius**2
    blocked_grid = binary_dilation(blocked.reshape(grid.size, grid.size), structure=disk)
    return free.reshape(grid.size, grid.size) & ~blocked_grid


def _same_rig(views: list[tuple[Observation, Pose]]) -> list[list[tuple[Observation, Pose]]]:
    """``views`` in groups of equal depth shape and dtype, intrinsics and camera poses, each in its given order."""
    groups: list[list[tuple[Observation, Pose]]] = []
    for view in views:
        observation = view[0]
        for group in groups:
            first = group[0][0]
            if (
                first.depth.shape == observation.depth.shape
                and first.depth.dtype == observation.depth.dtype
                and np.array_equal(first.intrinsics, observation.intrinsics)
                and np.array_equal(first.cam_to_agent, observation.cam_to_agent)
            ):
                group.append(view)
                break
        else:
            groups.append([view])
    return groups


def snap_to_traversable(traversable: np.ndarray, cell: tuple[int, int], max_cells: float) -> tuple[int, int] | None:
    """The traversable cell nearest to ``cell`` (itself if traversable), within ``max_cells``; None if none."""
    if traversable[cell]:
        return cell
    candidates = np.argwhere(traversable)
    if len(candidates) == 0:
        return None
    distances = np.linalg.norm(candidates - np.array(cell), axis=1)
    best = int(np.argmin(distances))
    return tuple(int(c) for c in candidates[best]) if distances[best] <= max_cells else None


def region_mask(
    traversable: np.ndarray, target_xy: np.ndarray, grid: BEVGrid, radius_m: float, snap_radius_m: float = 0.5
) -> np.ndarray | None:
    """R(p*): cells within geodesic ``radius_m`` of the target's cell on ``traversable`` (the target snapped to the
    nearest traversable cell within ``snap_radius_m``); None when no traversable cell is near the target."""
    cell = tuple(int(c) for c in grid.xy_to_cell(torch.as_tensor(target_xy, dtype=torch.float64)))
    if not bool(grid.cell_in_bounds(torch.tensor(cell))):
        return None
    source = snap_to_traversable(traversable, cell, snap_radius_m / grid.cell_m)
    if source is None:
        return None
    distance = geodesic_distance(traversable, np.array(source), grid.cell_m, limit_m=radius_m + 1e-3).numpy()
    return distance <= radius_m + 1e-6


def rejection_reason(sim: Simulator, episode: Episode, config: ConstructionConfig) -> str | None:
    """Why the paper's filters drop an episode, or None if it passes."""
    start, target = episode.start, np.asarray(episode.target_xy, dtype=np.float64)
    local = start.world_to_agent(target)
    if not bool(config.grid.in_bounds(torch.as_tensor(local))):
        return "outside_extent"
    start_height = sim.floor_height(episode.scene_id, (start.x, start.y))
    if abs(sim.floor_height(episode.scene_id, tuple(target)) - start_height) > config.max_height_change_m:
        return "height_change"
    offset = target - np.array([start.x, start.y])
    distance = float(np.linalg.norm(offset))
    angle = math.atan2(offset[1], offset[0])
    wall = sim.horizontal_ray_distance(episode.scene_id, (start.x, start.y), angle, start_height + config.ray_height_m)
    if wall < distance - config.exploration_margin_m:
        return "needs_exploration"
    return None


def construct_observation(
    sim: Simulator, group: list[Episode], config: ConstructionConfig, image_size: int | None = None
) -> tuple[ConstructedObservation | None, Counter]:
    """Build the records of one group of episodes sharing a start pose and timestep.

    Returns the observation (None when every episode was dropped) and the count of dropped episodes by reason.
    """
    rejected: Counter = Counter()
    kept = []
    for episode in group:
        reason = rejection_reason(sim, episode, config)
        if reason is None:
            kept.append(episode)
        else:
            rejected[reason] += 1
    if not kept:
        return None, rejected
    first = kept[0]
    start, scene_id, timestep = first.start, first.scene_id, first.timestep
    invalid_depth = 0

    def sanitised(observation: Observation) -> Observation:
        nonlocal invalid_depth
        observation.depth, count = sanitise_depth(observation.depth)
        invalid_depth += count
        return observation

    observation = sanitised(sim.render(scene_id, start, timestep, image_size))
    oracle = sim.traversable_map(scene_id, start, config.grid)
    if config.region_source == "oracle":
        supervision = oracle
    else:
        shots = [(pose, step) for episode in kept for pose, step in episode.window]
        rendered = sim.render_many(scene_id, shots, config.window_image_size, depth_only=True)
        window = [(observation, start)] + [(sanitised(o), pose) for o, (pose, _) in zip(rendered, shots, strict=True)]
        supervision = traversability_estimate(window, start, config)

    records, masks = [], []
    for k, episode in enumerate(kept):
        target = start.world_to_agent(np.asarray(episode.target_xy, dtype=np.float64))
        cell = tuple(int(c) for c in config.grid.xy_to_cell(torch.as_tensor(target)))
        if not oracle[cell]:
            # A navigation target is a navigable place (the paper's targets are graph viewpoints): one whose cell
            # the map marks as structure (within the agent radius of an obstacle) would make even a perfect
            # prediction structurally invalid.
            rejected["target_not_traversable"] += 1
            continue
        mask = region_mask(supervision, target, config.grid, config.region_radius_m, config.snap_radius_m)
        if mask is None or not mask.any():
            rejected["no_region"] += 1
            continue
        occluded, cause = occlusion_test(target, observation, config.occlusion_margin_m)
        counterfactual = episode.meta.get("counterfactual")
        if counterfactual is not None:
            swapped = start.world_to_agent(np.asarray(counterfactual["target_xy"], dtype=np.float64))
            counterfactual = {
                **counterfactual,
                "target_xy": swapped.tolist(),
                "referred_xy": _to_agent(start, counterfactual.get("referred_xy")),
                "stage1_answer": answer(swapped, config.d_range_m),
            }
        alternatives = episode.meta.get("alternatives")
        if alternatives is not None:
            alternatives = start.world_to_agent(np.asarray(alternatives, dtype=np.float64).reshape(-1, 2)).tolist()
        records.append(
            {
                "instruction": episode.instruction,
                "target_xy": target.tolist(),
                "distance_m": float(np.linalg.norm(target)),
                "occluded": occluded,
                "occlusion_cause": cause,
                "stage1_answer": answer(target, config.d_range_m),
                "family": episode.meta.get("family", "unknown"),
                "relation": episode.meta.get("relation", "unknown"),
                "template_id": episode.meta.get("template_id", ""),
                "referred": episode.meta.get("referred", []),
                "referred_xy": _to_agent(start, episode.meta.get("referred_xy")),
                "counterfactual": counterfactual,
                "corrupted": episode.meta.get("corrupted"),
                "alternatives": alternatives,
                "index_in_observation": k,
            }
        )
        masks.append(mask)
    if not records:
        return None, rejected
    constructed = ConstructedObservation(
        observation,
        oracle,
        records,
        masks,
        visible_pedestrians(observation),
        category_map(observation),
        invalid_depth=invalid_depth,
    )
    return constructed, rejected


def category_map(observation: Observation) -> np.ndarray:
    """(V, H, W) uint8: the furniture category seen at each pixel, numbered as :data:`CATEGORY_NAMES` (0 = none)."""
    categories = np.zeros(observation.depth.shape, dtype=np.uint8)
    if observation.instance is None:
        return categories
    unknown = sorted(set(observation.instance_categories.values()) - set(CATEGORY_NAMES))
    if unknown:
        raise ValueError(f"instance categories {unknown} are not in the catalogue's {list(CATEGORY_NAMES)}")
    for instance, name in observation.instance_categories.items():
        categories[observation.instance == instance] = 1 + CATEGORY_NAMES.index(name)
    return categories


def visible_pedestrians(observation: Observation) -> list[list[float]]:
    """Agent-frame floor positions (mean xy of their pixels' 3D points) of the pedestrians seen in any view, in
    ascending instance id."""
    if observation.instance is None:
        return []
    people = sorted(i for i, kind in observation.instance_classes.items() if kind == "pedestrian")
    masks = [mask for mask in (observation.instance == i for i in people) if mask.any()]
    if not masks:
        return []
    depth = torch.as_tensor(observation.depth)
    points = unproject_depth(depth, torch.as_tensor(observation.intrinsics), torch.as_tensor(observation.cam_to_agent))
    return [points[torch.as_tensor(mask) & (depth > 0)][:, :2].mean(dim=0).tolist() for mask in masks]

"""The procedural simulator: the :class:`beacon.sim.protocol.Simulator` protocol over generated houses.

Scene ``<split>-<k>`` is generated from a seed derived from (seed, split, k), so splits never share a scene.
Episodes come in groups of up to ``instructions_per_observation`` instructions sharing one start pose.
"""

from __future__ import annotations

import bisect
import hashlib
import math
from collections import OrderedDict
from collections.abc import Iterator, Sequence

import numpy as np

from beacon.geometry import BEVGrid
from beacon.geometry.geodesic import descend, geodesic_distance
from beacon.sim.procedural.instructions import FAMILY, SNAP_M, InstructionGenerator
from beacon.sim.procedural.renderer import Renderer, RigSpec
from beacon.sim.procedural.scene import AGENT_RADIUS, Scene, generate_scene
from beacon.sim.protocol import Episode, Observation, Pose

WORLD_CELL = 0.1
# Beyond the floor the rig cannot see at all (camera height / tan 45°, times √2 between two views).
MIN_TARGET_DISTANCE = 1.8
# Targets are kept only where a horizontal ray at this height (above furniture) reaches them: same room or
# through a doorway, never behind a wall (the pipeline's "needs exploration" filter uses the same test).
LOCAL_RAY_HEIGHT = 2.2
# A scene stops producing observations after this many start poses in a row gave too few instructions.
MAX_FAILED_STARTS = 40
# How often each relation is tried (accepted shares differ: landmark relations fail more often). "behind" and
# "past" are tried most because they are what occlusion is about.
RELATION_WEIGHTS = {
    "behind": 8.0,
    "past": 4.0,
    "in front of": 1.0,
    "left of": 1.2,
    "right of": 1.2,
    "next to": 1.0,
    "between": 1.2,
    "turn left": 0.5,
    "turn right": 0.5,
    "turn around": 0.5,
    "straight": 0.5,
    "through door": 1.0,
    "into room": 1.0,
    "down hallway": 1.0,
    "nearest corner": 0.4,
    "far corner": 0.25,
}


def scene_seed(seed: int, scene_id: str) -> int:
    """A stable 63-bit seed for a scene id (independent of Python's hash randomisation)."""
    digest = hashlib.sha256(f"{seed}:{scene_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def cumulative_weights(weights: np.ndarray) -> list[float]:
    """The normalised cumulative weights that :func:`weighted_draw` reads."""
    cdf = np.cumsum(weights)
    return (cdf / cdf[-1]).tolist()


def weighted_draw(rng: np.random.Generator, options: Sequence, cdf: list[float]):
    """``rng.choice(options, p=weights)`` as that method draws it — one uniform against the cumulative weights —
    without its checks of ``p`` on every draw: the same option and the same state of ``rng`` after it."""
    return options[bisect.bisect_right(cdf, rng.random())]


class ProceduralSimulator:
    """Procedural houses with furniture and pedestrians; deterministic from ``seed``."""

    def __init__(
        self,
        seed: int = 0,
        scenes: dict[str, int] | None = None,
        rig: RigSpec = RigSpec(),
        grid: BEVGrid = BEVGrid(6.4, 0.2),
        observations_per_scene: dict[str, int] | None = None,
        instructions_per_observation: int = 6,
        timesteps: int = 8,
        pedestrians: tuple[int, int] = (3, 6),
        cache_scenes: int = 4,
    ) -> None:
        self.seed = seed
        self.scenes = scenes or {"train": 200, "val": 40}
        self.rig = rig
        self.grid = grid
        self.observations_per_scene = observations_per_scene or {"train": 10, "val": 5}
        self.instructions_per_observation = instructions_per_observation
        self.timesteps = timesteps
        self.pedestrians = pedestrians
        self._cache: OrderedDict[str, tuple[Scene, Renderer, np.ndarray]] = OrderedDict()
        self._cache_size = cache_scenes

    # ---- protocol ------------------------------------------------------------------------------------------
    def scene_ids(self, split: str) -> list[str]:
        if split not in self.scenes:
            raise KeyError(f"unknown split {split!r}; available: {sorted(self.scenes)}")
        return [f"{split}-{k:04d}" for k in range(self.scenes[split])]

    def render(self, scene_id: str, pose: Pose, timestep: int = 0, size: int | None = None) -> Observation:
        return self._get(scene_id)[1].render(pose, timestep, size)

    def render_many(
        self, scene_id: str, shots: Sequence[tuple[Pose, int]], size: int | None = None, depth_only: bool = False
    ) -> list[Observation]:
        return self._get(scene_id)[1].render_many(shots, size, depth_only)

    def traversable_map(self, scene_id: str, pose: Pose, grid: BEVGrid) -> np.ndarray:
        centres = grid.cell_centers().double().numpy().reshape(-1, 2)
        world = pose.agent_to_world(centres)
        return self._get(scene_id)[0].is_free(world, AGENT_RADIUS).reshape(grid.size, grid.size)

    def geodesic_distance(self, scene_id: str, a_xy: Sequence[float], b_xy: Sequence[float]) -> float:
        free = self._get(scene_id)[2]
        field = geodesic_distance(free, np.array(self._cell(a_xy, free)), WORLD_CELL).numpy()
        return float(field[self._cell(b_xy, free)])

    def floor_height(self, scene_id: str, xy: Sequence[float]) -> float:
        return 0.0  # single-floor houses

    def horizontal_ray_distance(self, scene_id: str, origin_xy: Sequence[float], angle: float, height: float) -> float:
        lo, hi = self._get(scene_id)[0].wall_footprints(height)
        origin = np.asarray(origin_xy, dtype=np.float64)
        direction = np.array([np.cos(angle), np.sin(angle)])
        safe = np.where(np.abs(direction) < 1e-12, 1e-12, direction)
        t0 = (lo - origin) / safe
        t1 = (hi - origin) / safe
        near = np.minimum(t0, t1).max(axis=1)
        far = np.maximum(t0, t1).min(axis=1)
        hits = near[(far >= near) & (near > 0)]
        return float(hits.min()) if hits.size else float("inf")

    def episodes(self, scene_id: str) -> Iterator[list[Episode]]:
        split = scene_id.split("-")[0]
        scene, _, free = self._get(scene_id)
        rng = np.random.default_rng(scene_seed(self.seed + 1, scene_id))
        produced, failures = 0, 0
        while produced < self.observations_per_scene[split] and failures < MAX_FAILED_STARTS:
            timestep = int(rng.integers(0, self.timesteps - 3))
            start = self._sample_start(scene, free, timestep, rng)
            group = [] if start is None else self._instructions(scene_id, scene, free, start, timestep, rng)
            if len(group) >= max(2, self.instructions_per_observation // 2):
                produced, failures = produced + 1, 0
                yield group
            else:
                failures += 1

    # ---- internals -----------------------------------------------------------------------------------------
    def scene(self, scene_id: str) -> Scene:
        return self._get(scene_id)[0]

    def _get(self, scene_id: str) -> tuple[Scene, Renderer, np.ndarray]:
        if scene_id not in self._cache:
            scene = generate_scene(scene_seed(self.seed, scene_id), self.pedestrians, self.timesteps)
            self._cache[scene_id] = (scene, Renderer(scene, self.rig), scene.world_grid(WORLD_CELL, AGENT_RADIUS))
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        self._cache.move_to_end(scene_id)
        return self._cache[scene_id]

    @staticmethod
    def _cell(xy: Sequence[float], free: np.ndarray) -> tuple[int, int]:
        a = min(max(math.floor(xy[0] / WORLD_CELL), 0), free.shape[0] - 1)
        b = min(max(math.floor(xy[1] / WORLD_CELL), 0), free.shape[1] - 1)
        return a, b

    def _sample_start(self, scene: Scene, free: np.ndarray, timestep: int, rng: np.random.Generator) -> Pose | None:
        cells = np.argwhere(free)
        if len(cells) == 0:
            return None
        xy = (cells[int(rng.integers(len(cells)))] + 0.5) * WORLD_CELL
        if scene.static_clearance(xy[None], horizon=0.35)[0] < 0.35:
            return None
        people = scene.pedestrian_positions(timestep)
        if len(people) and np.min(np.linalg.norm(people - xy, axis=1)) < 0.9:
            return None
        return Pose(float(xy[0]), float(xy[1]), float(rng.uniform(-np.pi, np.pi)))

    def _instructions(
        self, scene_id: str, scene: Scene, free: np.ndarray, start: Pose, timestep: int, rng: np.random.Generator
    ) -> list[Episode]:
        position = np.array([start.x, start.y])
        from_start = geodesic_distance(free, np.array(self._cell(position, free)), WORLD_CELL).numpy()
        bound = self.grid.extent_m - self.grid.cell_m

        # Every world cell's centre (x and y, each (A, B)) and whether it can be a target at all from this start:
        # inside the local grid, reachable, not too near. A snap then only measures the cells of its window.
        a, b = np.meshgrid(np.arange(free.shape[0]), np.arange(free.shape[1]), indexing="ij")
        centres_x, centres_y = (a + 0.5) * WORLD_CELL, (b + 0.5) * WORLD_CELL
        local = start.world_to_agent(np.stack([centres_x, centres_y], axis=-1))
        targetable = np.maximum(np.abs(local[..., 0]), np.abs(local[..., 1])) < bound
        targetable &= np.isfinite(from_start)
        dx, dy = centres_x - position[0], centres_y - position[1]
        targetable &= np.sqrt(dx * dx + dy * dy) >= MIN_TARGET_DISTANCE  # the norm, per axis

        def snap(point: np.ndarray) -> np.ndarray | None:
            """The targetable cell centre nearest to ``point`` within SNAP_M, or None."""
            a0, b0 = self._cell(point - SNAP_M, free)
            a1, b1 = self._cell(point + SNAP_M, free)
            x, y = centres_x[a0 : a1 + 1, b0 : b1 + 1].ravel(), centres_y[a0 : a1 + 1, b0 : b1 + 1].ravel()
            dx, dy = x - point[0], y - point[1]
            distance = np.sqrt(dx * dx + dy * dy)  # the norm, per axis
            ok = targetable[a0 : a1 + 1, b0 : b1 + 1].ravel() & (distance <= SNAP_M)
            if not ok.any():
                return None
            nearest = int(np.argmin(distance[ok]))
            return np.array([x[ok][nearest], y[ok][nearest]])

        sight_by_target: dict[tuple[float, float], bool] = {}  # candidates come back to the same targets

        def in_sight(target: np.ndarray) -> bool:
            key = (float(target[0]), float(target[1]))
            if key not in sight_by_target:
                sight_by_target[key] = self._reachable_by_sight(scene_id, position, target)
            return sight_by_target[key]

        local_objects = [o for o in scene.objects if np.abs(start.world_to_agent(o.center)).max() < bound]
        generator = InstructionGenerator(scene, position, start.yaw, local_objects, snap, rng)
        relations = list(FAMILY)
        weights = np.array([RELATION_WEIGHTS[r] for r in relations])
        weights /= weights.sum()
        cdf = cumulative_weights(weights)
        chosen: list[Episode] = []
        for _ in range(self.instructions_per_observation * 12):
            if len(chosen) == self.instructions_per_observation:
                break
            relation = weighted_draw(rng, relations, cdf)
            candidate = generator.candidate(relation)
            if candidate is None:
                continue
            if any(np.linalg.norm(candidate.target_xy - np.array(e.target_xy)) < 1.0 for e in chosen):
                continue
            if any(candidate.instruction == e.instruction for e in chosen):
                continue
            if not in_sight(candidate.target_xy):
                continue
            swap = candidate.counterfactual
            if swap is not None and not in_sight(np.array(swap["target_xy"])):
                continue
            if swap is not None:
                swap = {
                    **swap,
                    "referred": [scene.objects[i].name for i in swap["referred"]],
                    "referred_xy": [scene.objects[i].center.tolist() for i in swap["referred"]],
                }
            meta = {
                "family": candidate.family,
                "relation": candidate.relation,
                "template_id": candidate.template_id,
                "referred": [scene.objects[i].name for i in candidate.referred],
                # World-frame footprint centres of the referred objects (the referent supervision of fusion=referent).
                "referred_xy": [scene.objects[i].center.tolist() for i in candidate.referred],
                "counterfactual": swap,
                "corrupted": candidate.corrupted,
                # Only for the kept ones: every referable object's target costs a snap each.
                "alternatives": generator.relation_targets(candidate.relation) if swap is not None else None,
            }
            window = self._window(free, position, candidate.target_xy, timestep, from_start)
            chosen.append(
                Episode(
                    scene_id,
                    start,
                    candidate.instruction,
                    tuple(map(float, candidate.target_xy)),
                    window,
                    timestep,
                    meta,
                )
            )
        return chosen

    def _reachable_by_sight(self, scene_id: str, start: np.ndarray, target: np.ndarray) -> bool:
        offset = target - start
        angle = float(np.arctan2(offset[1], offset[0]))
        return self.horizontal_ray_distance(scene_id, start, angle, LOCAL_RAY_HEIGHT) >= np.linalg.norm(offset) - 0.3

    def _window(
        self, free: np.ndarray, start: np.ndarray, target: np.ndarray, timestep: int, from_start: np.ndarray
    ) -> list[tuple[Pose, int]]:
        """Two poses on the shortest path: about 1 m before the target and at it, at the next timesteps.
        ``from_start`` (A, B) is the geodesic distance from the start's cell: the path's length, so the search
        from the target stops just past the start (the descent only visits nearer cells)."""
        target_cell = self._cell(target, free)
        length = float(from_start[target_cell])
        # Limited to the path's length (with a margin over rounding): the descent from the start only visits
        # cells nearer the target than the start, whose distances the limit leaves exact.
        field = geodesic_distance(free, np.array(target_cell), WORLD_CELL, limit_m=length + 0.05).numpy()
        path = descend(field, self._cell(start, free))
        points = (np.array(path) + 0.5) * WORLD_CELL
        before = points[max(0, len(points) - 1 - int(1.0 / WORLD_CELL))]
        heading = np.arctan2(*(points[-1] - before)[::-1]) if len(points) > 1 else 0.0
        return [
            (Pose(float(before[0]), float(before[1]), float(heading)), min(timestep + 1, self.timesteps - 1)),
            (Pose(float(points[-1][0]), float(points[-1][1]), float(heading)), min(timestep + 2, self.timesteps - 1)),
        ]

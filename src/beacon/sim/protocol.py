"""The simulator protocol: everything the construction pipeline may ask of a simulator, and nothing more.

World frame: metres, z up, floor at the scene's floor height. A :class:`Pose` places the agent (x, y on the
floor, yaw about +z; yaw 0 looks along world +x). Everything returned in the *agent* frame follows docs/geometry.md.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from beacon.geometry import BEVGrid


@dataclass(frozen=True)
class Pose:
    """Agent pose in the world: floor position (x, y) in metres and yaw in radians."""

    x: float
    y: float
    yaw: float

    def world_to_agent(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world xy -> (..., 2) agent-frame xy."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        d = np.asarray(xy, dtype=np.float64) - np.array([self.x, self.y])
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def agent_to_world(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) agent-frame xy -> (..., 2) world xy."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        a = np.asarray(xy, dtype=np.float64)
        return np.stack([self.x + c * a[..., 0] - s * a[..., 1], self.y + s * a[..., 0] + c * a[..., 1]], axis=-1)


@dataclass
class Observation:
    """The surround-view RGB-D rig at one pose and time.

    rgb (V, H, W, 3) uint8, depth (V, H, W) float32 z-depth metres (0 = invalid), intrinsics (V, 3, 3),
    cam_to_agent (V, 4, 4), instance (V, H, W) int32 id of the primitive seen per pixel (−1 = nothing; used
    for occlusion causes), and each id's class in ``instance_classes`` ("wall", "furniture", "pedestrian",
    "floor", "ceiling"), and ``instance_categories`` the furniture category of each furniture id where the simulator
    knows it (the procedural catalogue's names; empty otherwise).
    """

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: np.ndarray
    cam_to_agent: np.ndarray
    instance: np.ndarray | None = None
    instance_classes: dict[int, str] = field(default_factory=dict)
    instance_categories: dict[int, str] = field(default_factory=dict)


@dataclass
class Episode:
    """One (start, instruction, target) record with what the pipeline needs around it.

    ``target_xy`` is in the world frame; ``window`` holds poses (with their timesteps) along the path near the
    target, used to estimate traversability from depth. ``meta`` carries generator facts stored with the sample
    (family, relation, referred object, template id, counterfactual, ...), all JSON-serialisable.
    """

    scene_id: str
    start: Pose
    instruction: str
    target_xy: tuple[float, float]
    window: Sequence[tuple[Pose, int]] = ()
    timestep: int = 0
    meta: dict = field(default_factory=dict)


@runtime_checkable
class Simulator(Protocol):
    """What a simulator provides to :mod:`beacon.data.construction`."""

    def render(self, scene_id: str, pose: Pose, timestep: int = 0, size: int | None = None) -> Observation:
        """The 4-view RGB-D rig at ``pose`` and ``timestep``; ``size`` overrides the image side in pixels."""
        ...

    def render_many(
        self, scene_id: str, shots: Sequence[tuple[Pose, int]], size: int | None = None, depth_only: bool = False
    ) -> list[Observation]:
        """``render`` for each (pose, timestep) of ``shots``, in order; a simulator may render them together. With
        ``depth_only`` only the depth and the rig are asked for: a simulator may then leave rgb black and instance
        None."""
        ...

    def traversable_map(self, scene_id: str, pose: Pose, grid: BEVGrid) -> np.ndarray:
        """(G, G) bool oracle map of static structure in the agent frame of ``pose`` (people excluded)."""
        ...

    def geodesic_distance(self, scene_id: str, a_xy: Sequence[float], b_xy: Sequence[float]) -> float:
        """World-frame geodesic distance between two floor points (inf if unreachable)."""
        ...

    def floor_height(self, scene_id: str, xy: Sequence[float]) -> float:
        """Floor height (world z) under a world point."""
        ...

    def horizontal_ray_distance(self, scene_id: str, origin_xy: Sequence[float], angle: float, height: float) -> float:
        """Distance along a horizontal ray at ``height`` from ``origin_xy`` at world ``angle`` to the first
        static-structure hit (walls; inf if none). Approximates 'needs exploration beyond the local area'."""
        ...

    def episodes(self, scene_id: str) -> Iterator[list[Episode]]:
        """Groups of episodes that share one start pose and timestep (one observation each)."""
        ...

    def scene_ids(self, split: str) -> list[str]:
        """The scenes of a split; splits never share a scene."""
        ...

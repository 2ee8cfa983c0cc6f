"""The simulator protocol on habitat-sim (optional: habitat-sim is imported only when a simulator is built).

Frames. beacon's world frame is Matterport3D's: metres, z up. Habitat rotates Matterport3D meshes to its own
y-up frame (y up, an unrotated agent looks along −z), so a beacon world point (x, y, z) is the Habitat point
(x, z, −y). :func:`beacon_to_habitat` and :func:`habitat_to_beacon` are the only places that convert; the
agent's yaw maps to a rotation of θ = yaw − π/2 about Habitat's +y (:func:`habitat_agent_rotation`), since
Habitat's −z is beacon's +y (yaw π/2).

Storeys. The protocol is 2-D (a pose is x, y, yaw), but Matterport3D houses have several floors. Queries
resolve the floor under an xy by snapping to the navmesh from the *current level* of the scene: the floor height
of the start of the episode group most recently yielded by :meth:`HabitatSimulator.episodes`, or the one set with
:meth:`HabitatSimulator.set_level`; before either, the lowest point of the navmesh.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beacon.geometry import BEVGrid, rig
from beacon.sim.landmark_rxr import LandmarkRxR
from beacon.sim.protocol import Episode, Observation, Pose

#: How to install habitat-sim (it has no wheel on PyPI).
INSTALL_HINT = "conda install habitat-sim -c conda-forge -c aihabitat"


def beacon_to_habitat(points: Sequence[float] | np.ndarray) -> np.ndarray:
    """(..., 3) beacon world points (x, y, z up) -> (..., 3) Habitat world points (x, z, −y)."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def habitat_to_beacon(points: Sequence[float] | np.ndarray) -> np.ndarray:
    """(..., 3) Habitat world points (y up) -> (..., 3) beacon world points (x, −z, y); inverse of the above."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def habitat_agent_rotation(yaw: float) -> np.ndarray:
    """(4,) quaternion coefficients [x, y, z, w] of a Habitat agent facing beacon world yaw ``yaw``."""
    half = (yaw - math.pi / 2.0) / 2.0
    return np.array([0.0, math.sin(half), 0.0, math.cos(half)])


def _import_habitat_sim() -> tuple[Any, Any]:
    try:
        import habitat_sim
        import magnum
    except ImportError as error:
        raise ImportError(
            f"HabitatSimulator needs habitat-sim, which does not import here ({error}). Install it into this "
            f"environment with `{INSTALL_HINT}` (Linux/macOS, Python 3.9+); see docs/habitat.md."
        ) from error
    return habitat_sim, magnum


class HabitatSimulator:
    """:class:`~beacon.sim.protocol.Simulator` on habitat-sim scenes (e.g. Matterport3D) and Landmark-RxR episodes.

    ``scenes_dir / scene_path.format(scan=...)`` is a scene's mesh (the navmesh lies next to it with the suffix
    ``.navmesh``); ``splits`` maps each split to its scans (no scan in two splits); ``landmark_rxr`` provides
    :meth:`episodes`. The rig is ``num_views`` RGB-D camera pairs at ``camera_height_m`` with yaws 2πk/V (front,
    left, back, right for V = 4), ``hfov_deg`` horizontal field of view and square images of ``image_size``.
    ``enable_physics`` (default: whether habitat-sim was built with Bullet) is needed by
    :meth:`horizontal_ray_distance`. Habitat scenes are static: ``timestep`` changes nothing.
    """

    def __init__(
        self,
        scenes_dir: str | Path,
        splits: Mapping[str, Sequence[str]],
        landmark_rxr: LandmarkRxR | None = None,
        *,
        image_size: int = 112,
        num_views: int = 4,
        hfov_deg: float = 90.0,
        camera_height_m: float = 1.25,
        scene_path: str = "{scan}/{scan}.glb",
        scene_dataset_config: str | None = None,
        gpu_device_id: int = 0,
        enable_physics: bool | None = None,
        max_y_delta_m: float = 0.5,
        max_ray_m: float = 100.0,
    ) -> None:
        self._hs, self._mn = _import_habitat_sim()
        owner: dict[str, str] = {}
        for split, scans in splits.items():
            for scan in scans:
                if owner.setdefault(scan, split) != split:
                    raise ValueError(f"scene {scan!r} is in splits {owner[scan]!r} and {split!r}; splits never share")
        self.scenes_dir = Path(scenes_dir)
        self.splits = {split: list(scans) for split, scans in splits.items()}
        self.landmark_rxr = landmark_rxr
        self.image_size = image_size
        self.num_views = num_views
        self.hfov_deg = hfov_deg
        self.camera_height_m = camera_height_m
        self.scene_path = scene_path
        self.scene_dataset_config = scene_dataset_config
        self.gpu_device_id = gpu_device_id
        self.enable_physics = bool(self._hs.built_with_bullet) if enable_physics is None else enable_physics
        self.max_y_delta_m = max_y_delta_m
        self.max_ray_m = max_ray_m
        self._sim: Any = None
        self._loaded: tuple[str, int] | None = None
        self._levels: dict[str, float] = {}

    # --- the backend -------------------------------------------------------------------------------------------

    def _configuration(self, scene_file: Path, size: int) -> Any:
        hs, mn = self._hs, self._mn
        backend = hs.SimulatorConfiguration()
        backend.scene_id = str(scene_file)
        if self.scene_dataset_config is not None:
            backend.scene_dataset_config_file = self.scene_dataset_config
        backend.gpu_device_id = self.gpu_device_id
        backend.enable_physics = self.enable_physics
        specs = []
        for k in range(self.num_views):
            for kind, sensor_type in (("rgb", hs.SensorType.COLOR), ("depth", hs.SensorType.DEPTH)):
                spec = hs.CameraSensorSpec()
                spec.uuid = f"{kind}_{k}"
                spec.sensor_type = sensor_type
                spec.sensor_subtype = hs.SensorSubType.PINHOLE
                spec.resolution = [size, size]
                spec.hfov = mn.Deg(self.hfov_deg)
                spec.position = [0.0, self.camera_height_m, 0.0]
                spec.orientation = [0.0, 2.0 * math.pi * k / self.num_views, 0.0]  # yaw about the agent's up
                specs.append(spec)
        agent = hs.agent.AgentConfiguration()
        agent.sensor_specifications = specs
        return hs.Configuration(backend, [agent])

    def backend(self, scene_id: str, size: int | None = None) -> Any:
        """The ``habitat_sim.Simulator`` with ``scene_id`` loaded (reconfigured when the scene or ``size`` changes;
        ``size=None`` accepts the loaded image size)."""
        if self._loaded is not None and self._loaded[0] == scene_id and size in (None, self._loaded[1]):
            return self._sim
        side = self.image_size if size is None else size
        scene_file = self.scenes_dir / self.scene_path.format(scan=scene_id)
        if not scene_file.is_file():
            raise FileNotFoundError(f"no scene file {scene_file} for scene {scene_id!r} (see docs/habitat.md)")
        config = self._configuration(scene_file, side)
        if self._sim is None:
            self._sim = self._hs.Simulator(config)
        else:
            self._sim.reconfigure(config)
        self._loaded = (scene_id, side)
        if not self._sim.pathfinder.is_loaded:
            raise RuntimeError(f"no navmesh for scene {scene_id!r}: expected {scene_file.with_suffix('.navmesh')}")
        return self._sim

    def close(self) -> None:
        """Release the habitat-sim backend."""
        if self._sim is not None:
            self._sim.close()
        self._sim, self._loaded = None, None

    # --- storeys -----------------------------------------------------------------------------------------------

    def set_level(self, scene_id: str, floor_z: float) -> None:
        """Make 2-D queries in ``scene_id`` resolve to the floor near world height ``floor_z``."""
        self._levels[scene_id] = float(floor_z)

    def _level(self, sim: Any, scene_id: str) -> float:
        if scene_id in self._levels:
            return self._levels[scene_id]
        lower, _ = sim.pathfinder.get_bounds()
        return float(np.asarray(lower, dtype=np.float64)[1])  # Habitat y is beacon z

    def _floor_point(self, sim: Any, scene_id: str, xy: Sequence[float]) -> np.ndarray:
        """(3,) the navmesh point (beacon world) nearest to ``xy`` at the scene's current level."""
        query = beacon_to_habitat([float(xy[0]), float(xy[1]), self._level(sim, scene_id)]).astype(np.float32)
        snapped = np.asarray(sim.pathfinder.snap_point(query), dtype=np.float64)
        if not np.all(np.isfinite(snapped)):
            raise ValueError(f"no navmesh near {tuple(xy)} in scene {scene_id!r}")
        return habitat_to_beacon(snapped)

    # --- the protocol ------------------------------------------------------------------------------------------

    def render(self, scene_id: str, pose: Pose, timestep: int = 0, size: int | None = None) -> Observation:
        """The rig at ``pose``: rgb (V, S, S, 3) uint8, depth (V, S, S) float32 z-depth in metres (Habitat's depth
        sensor gives z-depth, 0 where no geometry; non-finite values are set to 0), intrinsics and cam_to_agent
        from :func:`beacon.geometry.rig`. ``timestep`` is ignored (static scenes)."""
        side = self.image_size if size is None else size
        sim = self.backend(scene_id, side)
        floor = self.floor_height(scene_id, (pose.x, pose.y))
        state = self._hs.AgentState()
        state.position = beacon_to_habitat([pose.x, pose.y, floor]).astype(np.float32)
        state.rotation = habitat_agent_rotation(pose.yaw)
        sim.get_agent(0).set_state(state)
        observations = sim.get_sensor_observations()
        rgb = np.stack([np.asarray(observations[f"rgb_{k}"])[..., :3] for k in range(self.num_views)])
        depth = np.stack([np.asarray(observations[f"depth_{k}"], dtype=np.float32) for k in range(self.num_views)])
        depth = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
        intrinsics, cam_to_agent = rig(self.num_views, self.hfov_deg, self.camera_height_m, (side, side))
        return Observation(
            rgb=rgb.astype(np.uint8),
            depth=depth,
            intrinsics=intrinsics.numpy(),
            cam_to_agent=cam_to_agent.numpy(),
        )

    def render_many(
        self, scene_id: str, shots: Sequence[tuple[Pose, int]], size: int | None = None, depth_only: bool = False
    ) -> list[Observation]:
        """``render`` for each (pose, timestep) of ``shots``, one after another (one agent state at a time); the
        sensors give colour with the depth, so ``depth_only`` changes nothing."""
        return [self.render(scene_id, pose, timestep, size) for pose, timestep in shots]

    def traversable_map(self, scene_id: str, pose: Pose, grid: BEVGrid) -> np.ndarray:
        """(G, G) bool: ``pathfinder.is_navigable`` at each cell centre, on the floor under the agent (a cell is
        traversable when the navmesh is there within ``max_y_delta_m`` of that floor height)."""
        sim = self.backend(scene_id)
        floor = self.floor_height(scene_id, (pose.x, pose.y))
        world_xy = pose.agent_to_world(grid.cell_centers().double().numpy())  # (G, G, 2)
        points = np.concatenate([world_xy, np.full((*world_xy.shape[:2], 1), floor)], axis=-1)
        habitat_points = beacon_to_habitat(points).astype(np.float32).reshape(-1, 3)
        navigable = [sim.pathfinder.is_navigable(p, self.max_y_delta_m) for p in habitat_points]
        return np.asarray(navigable, dtype=bool).reshape(grid.size, grid.size)

    def geodesic_distance(self, scene_id: str, a_xy: Sequence[float], b_xy: Sequence[float]) -> float:
        """Navmesh geodesic between the floor points under ``a_xy`` and ``b_xy`` (``ShortestPath`` +
        ``pathfinder.find_path``); inf when no path connects them."""
        sim = self.backend(scene_id)
        path = self._hs.ShortestPath()
        path.requested_start = beacon_to_habitat(self._floor_point(sim, scene_id, a_xy)).astype(np.float32)
        path.requested_end = beacon_to_habitat(self._floor_point(sim, scene_id, b_xy)).astype(np.float32)
        if not sim.pathfinder.find_path(path):
            return math.inf
        return float(path.geodesic_distance)

    def floor_height(self, scene_id: str, xy: Sequence[float]) -> float:
        """World z of the navmesh (``pathfinder.snap_point``) nearest to ``xy`` at the scene's current level."""
        return float(self._floor_point(self.backend(scene_id), scene_id, xy)[2])

    def horizontal_ray_distance(self, scene_id: str, origin_xy: Sequence[float], angle: float, height: float) -> float:
        """Distance along a horizontal ray ``height`` metres above the floor under ``origin_xy`` at world ``angle``
        to the first hit on the scene's stage mesh (``sim.cast_ray``); inf within ``max_ray_m`` of nothing.

        Matterport3D meshes hold furniture as well as walls, so pick ``height`` above the furniture to see walls.
        """
        sim = self.backend(scene_id)
        if not self.enable_physics or not hasattr(sim, "cast_ray"):
            raise NotImplementedError(
                "horizontal_ray_distance casts rays with habitat-sim's Bullet physics: install the Bullet build "
                "(`conda install habitat-sim withbullet -c conda-forge -c aihabitat`) and keep enable_physics on"
            )
        floor = self.floor_height(scene_id, origin_xy)
        origin = beacon_to_habitat([float(origin_xy[0]), float(origin_xy[1]), floor + height])
        direction = beacon_to_habitat([math.cos(angle), math.sin(angle), 0.0])
        ray = self._hs.geo.Ray(self._mn.Vector3(*origin), self._mn.Vector3(*direction))
        results = sim.cast_ray(ray, max_distance=self.max_ray_m)  # unit direction: distances in metres
        stage = getattr(self._hs, "stage_id", -1)
        hits = [hit.ray_distance for hit in results.hits if hit.object_id == stage] if results.has_hits() else []
        return float(min(hits)) if hits else math.inf

    def episodes(self, scene_id: str) -> Iterator[list[Episode]]:
        """The Landmark-RxR episodes of ``scene_id``, grouped by shared start; before yielding a group, the scene's
        level is set to its start's floor height, so later queries resolve on that storey."""
        if self.landmark_rxr is None:
            raise ValueError("HabitatSimulator was built without a Landmark-RxR reader (landmark_rxr=...)")
        return self._episode_groups(scene_id, self.landmark_rxr.groups(scene_id))

    def _episode_groups(self, scene_id: str, groups: list[list[Episode]]) -> Iterator[list[Episode]]:
        for group in groups:
            self.set_level(scene_id, group[0].meta["start_z"])
            yield group

    def scene_ids(self, split: str) -> list[str]:
        """The scans configured for ``split``."""
        if split not in self.splits:
            raise ValueError(f"unknown split {split!r}; configured: {sorted(self.splits)}")
        return list(self.splits[split])

"""The Habitat path without habitat-sim: lazy import, frame conversions, and the simulator's plumbing on a stand-in
module; plus a protocol check on a real scene that runs only where habitat-sim imports and a scene is given."""

from __future__ import annotations

import importlib
import inspect
import math
import os
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from beacon.geometry import BEVGrid, rig
from beacon.sim.habitat import HabitatSimulator, beacon_to_habitat, habitat_agent_rotation, habitat_to_beacon
from beacon.sim.landmark_rxr import LandmarkRxR
from beacon.sim.protocol import Pose, Simulator

FIXTURES = Path(__file__).parent / "fixtures"
SQRT_HALF = math.sqrt(0.5)


# --- without habitat-sim ----------------------------------------------------------------------------------------


def test_module_imports_and_construction_explains_the_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "habitat_sim", None)  # makes `import habitat_sim` raise ImportError
    monkeypatch.delitem(sys.modules, "beacon.sim.habitat")
    module = importlib.import_module("beacon.sim.habitat")
    with pytest.raises(ImportError, match=r"conda install habitat-sim -c conda-forge -c aihabitat"):
        module.HabitatSimulator("scenes", {"train": ["scan0"]})


def test_class_satisfies_the_protocol() -> None:
    assert issubclass(HabitatSimulator, Simulator)
    names = ("render", "traversable_map", "geodesic_distance", "floor_height", "horizontal_ray_distance")
    for name in (*names, "episodes", "scene_ids"):
        expected = list(inspect.signature(getattr(Simulator, name)).parameters)
        assert list(inspect.signature(getattr(HabitatSimulator, name)).parameters) == expected, name


# --- frames -----------------------------------------------------------------------------------------------------


def test_frame_conversion_by_hand() -> None:
    np.testing.assert_allclose(beacon_to_habitat([1.0, 2.0, 3.0]), [1.0, 3.0, -2.0])
    np.testing.assert_allclose(habitat_to_beacon([1.0, 3.0, -2.0]), [1.0, 2.0, 3.0])
    # Habitat up (+y) is beacon up (+z); Habitat's unrotated forward (−z) is beacon +y; x is shared.
    np.testing.assert_allclose(habitat_to_beacon([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(habitat_to_beacon([0.0, 0.0, -1.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(habitat_to_beacon([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
    # The conversion is a proper rotation (columns are the images of beacon's axes): handedness is kept.
    matrix = beacon_to_habitat(np.eye(3)).T
    np.testing.assert_array_equal(matrix, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    assert np.linalg.det(matrix) == pytest.approx(1.0)


def test_frame_conversion_round_trips_batches() -> None:
    points = np.random.default_rng(0).normal(size=(2, 5, 3))
    assert beacon_to_habitat(points).shape == (2, 5, 3)
    np.testing.assert_allclose(habitat_to_beacon(beacon_to_habitat(points)), points)
    np.testing.assert_allclose(beacon_to_habitat(habitat_to_beacon(points)), points)


def _rotate(quaternion_xyzw: np.ndarray, vector: list[float]) -> np.ndarray:
    """v' = v + 2w (q × v) + 2 q × (q × v) for a unit quaternion (q, w)."""
    q, w = np.asarray(quaternion_xyzw[:3]), quaternion_xyzw[3]
    v = np.asarray(vector, dtype=np.float64)
    return v + 2.0 * w * np.cross(q, v) + 2.0 * np.cross(q, np.cross(q, v))


def test_agent_rotation_by_hand() -> None:
    # yaw π/2 looks along beacon +y = Habitat −z: Habitat's unrotated agent.
    np.testing.assert_allclose(habitat_agent_rotation(math.pi / 2), [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    # yaw 0 looks along +x: a −90° turn about Habitat +y, q = (0, sin(−π/4), 0, cos(−π/4)).
    np.testing.assert_allclose(habitat_agent_rotation(0.0), [0.0, -SQRT_HALF, 0.0, SQRT_HALF], atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.3, -2.5])
def test_agent_rotation_faces_the_yaw(yaw: float) -> None:
    q = habitat_agent_rotation(yaw)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    forward = habitat_to_beacon(_rotate(q, [0.0, 0.0, -1.0]))  # Habitat agents look along local −z
    left = habitat_to_beacon(_rotate(q, [-1.0, 0.0, 0.0]))  # and have local +x on their right
    np.testing.assert_allclose(forward, [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-12)
    np.testing.assert_allclose(left, [-math.sin(yaw), math.cos(yaw), 0.0], atol=1e-12)


# --- the simulator's plumbing on a stand-in for habitat_sim -------------------------------------------------------


class _Bag:
    def __init__(self, **attributes: object) -> None:
        self.__dict__.update(attributes)


class _PathFinder:
    """A flat navmesh at every query height; navigable where the stand-in module's ``navigable`` says."""

    is_loaded = True

    def __init__(self, module: types.ModuleType) -> None:
        self.module = module

    def get_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([-10.0, -1.0, -10.0]), np.array([10.0, 3.0, 10.0])

    def snap_point(self, point: np.ndarray) -> np.ndarray:
        return np.asarray(point, dtype=np.float32)

    def is_navigable(self, point: np.ndarray, max_y_delta: float = 0.5) -> bool:
        return bool(self.module.navigable(np.asarray(point)))

    def find_path(self, path: _Bag) -> bool:
        start, end = np.asarray(path.requested_start), np.asarray(path.requested_end)
        found = self.module.navigable(end)
        path.geodesic_distance = float(np.linalg.norm(end - start)) if found else math.inf
        return bool(found)


class _Backend:
    def __init__(self, config: _Bag, module: types.ModuleType) -> None:
        self.config = config
        self.pathfinder = _PathFinder(module)
        self.agent = _Bag()
        self.agent.set_state = lambda state: setattr(self.agent, "state", state)
        self.rays: list[_Bag] = []

    def reconfigure(self, config: _Bag) -> None:
        self.config = config

    def get_agent(self, agent_id: int) -> _Bag:
        return self.agent

    def get_sensor_observations(self) -> dict[str, np.ndarray]:
        observations = {}
        for spec in self.config.agents[0].sensor_specifications:
            height, width = spec.resolution
            k = int(spec.uuid.split("_")[1])
            if spec.sensor_type == "color":
                observations[spec.uuid] = np.full((height, width, 4), 10 * k + 1, dtype=np.uint8)
            else:
                depth = np.full((height, width), k + 0.5, dtype=np.float32)
                depth[0, 0] = np.nan
                observations[spec.uuid] = depth
        return observations

    def cast_ray(self, ray: _Bag, max_distance: float) -> _Bag:
        self.rays.append(ray)
        hits = [_Bag(ray_distance=1.0, object_id=5), _Bag(ray_distance=3.0, object_id=-1)]
        return _Bag(hits=hits, has_hits=lambda: True)

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def fake_habitat(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    module = types.ModuleType("habitat_sim")
    module.built_with_bullet = True
    module.stage_id = -1
    module.navigable = lambda point: True
    module.SimulatorConfiguration = _Bag
    module.CameraSensorSpec = _Bag
    module.SensorType = _Bag(COLOR="color", DEPTH="depth")
    module.SensorSubType = _Bag(PINHOLE="pinhole")
    module.agent = _Bag(AgentConfiguration=_Bag)
    module.Configuration = lambda sim_cfg, agents: _Bag(sim_cfg=sim_cfg, agents=agents)
    module.Simulator = lambda config: _Backend(config, module)
    module.AgentState = _Bag
    module.ShortestPath = _Bag
    module.geo = _Bag(Ray=lambda origin, direction: _Bag(origin=origin, direction=direction))
    magnum = types.ModuleType("magnum")
    magnum.Deg = lambda degrees: ("deg", degrees)
    magnum.Vector3 = lambda *coords: tuple(coords)
    monkeypatch.setitem(sys.modules, "habitat_sim", module)
    monkeypatch.setitem(sys.modules, "magnum", magnum)
    return module


def _simulator(tmp_path: Path, **kwargs: object) -> HabitatSimulator:
    (tmp_path / "scan0").mkdir()
    (tmp_path / "scan0" / "scan0.glb").write_bytes(b"")
    landmark_rxr = LandmarkRxR(FIXTURES / "landmark_rxr_small.json", connectivity_dir=FIXTURES)
    return HabitatSimulator(tmp_path, {"train": ["scan0"], "val": ["scan1"]}, landmark_rxr, **kwargs)


def test_sensors_match_the_rig(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path, image_size=16)
    config = sim.backend("scan0").config
    assert config.sim_cfg.scene_id == str(tmp_path / "scan0" / "scan0.glb")
    assert config.sim_cfg.enable_physics is True
    specs = config.agents[0].sensor_specifications
    assert [s.uuid for s in specs] == ["rgb_0", "depth_0", "rgb_1", "depth_1", "rgb_2", "depth_2", "rgb_3", "depth_3"]
    _, cam_to_agent = rig(4, 90.0, 1.25, (16, 16))
    for spec in specs:
        k = int(spec.uuid.split("_")[1])
        assert spec.resolution == [16, 16]
        assert spec.hfov == ("deg", 90.0)
        assert spec.position == [0.0, 1.25, 0.0]
        pitch, yaw, roll = spec.orientation
        assert (pitch, roll) == (0.0, 0.0)
        # a sensor turned by `yaw` about the agent's up looks along local (−sin, 0, −cos); Habitat's agent-local
        # (x right, y up, −z forward) is beacon's agent frame (−z, −x, y)
        local = np.array([-math.sin(yaw), 0.0, -math.cos(yaw)])
        optical_axis = np.array([-local[2], -local[0], local[1]])
        np.testing.assert_allclose(optical_axis, cam_to_agent[k, :3, 2].double().numpy(), atol=1e-6)


def test_render_places_the_agent_and_cleans_depth(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path, image_size=8)
    sim.set_level("scan0", 0.25)
    observation = sim.render("scan0", Pose(1.0, 2.0, 0.0), size=6)
    state = sim.backend("scan0").agent.state
    np.testing.assert_allclose(state.position, [1.0, 0.25, -2.0])  # (x, floor, −y)
    np.testing.assert_allclose(state.rotation, [0.0, -SQRT_HALF, 0.0, SQRT_HALF])
    assert observation.rgb.shape == (4, 6, 6, 3) and observation.rgb.dtype == np.uint8
    assert [int(observation.rgb[k, 0, 0, 0]) for k in range(4)] == [1, 11, 21, 31]  # view order, alpha dropped
    assert observation.depth.shape == (4, 6, 6) and observation.depth.dtype == np.float32
    assert observation.depth[2, 0, 0] == 0.0  # NaN -> invalid
    assert observation.depth[2, 1, 1] == pytest.approx(2.5)
    intrinsics, cam_to_agent = rig(4, 90.0, 1.25, (6, 6))
    np.testing.assert_allclose(observation.intrinsics, intrinsics.numpy())
    np.testing.assert_allclose(observation.cam_to_agent, cam_to_agent.numpy())


def test_traversable_map_samples_cell_centres_in_the_world(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    # Navigable where world y > 2 and world x < 1, written in Habitat coordinates (world x = hx, world y = −hz).
    fake_habitat.navigable = lambda p: (-p[2] > 2.0) and (p[0] < 1.0)
    sim = _simulator(tmp_path)
    # Agent at (1, 2) facing +y: agent forward (x > 0) is world y > 2, agent left (y > 0) is world x < 1.
    # G = 4, cell centres at ±0.1, ±0.3: rows i = 0, 1 are ahead, columns j = 0, 1 are on the left.
    grid = BEVGrid(extent_m=0.4, cell_m=0.2)
    expected = np.zeros((4, 4), dtype=bool)
    expected[:2, :2] = True
    np.testing.assert_array_equal(sim.traversable_map("scan0", Pose(1.0, 2.0, math.pi / 2), grid), expected)


def test_queries_use_the_level(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path)
    assert sim.floor_height("scan0", (0.0, 0.0)) == pytest.approx(-1.0)  # the navmesh's lowest point
    groups = sim.episodes("scan0")
    next(groups)  # starts at vpA, floor 0
    assert sim.floor_height("scan0", (0.0, 0.0)) == pytest.approx(0.0)
    group = next(groups)  # starts at vpC, floor 0.25
    assert [e.meta["start_viewpoint"] for e in group] == ["vpC"]
    assert sim.floor_height("scan0", (5.0, 5.0)) == pytest.approx(0.25)


def test_geodesic_and_ray_plumbing(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path)
    sim.set_level("scan0", 0.0)
    assert sim.geodesic_distance("scan0", (0.0, 0.0), (3.0, 4.0)) == pytest.approx(5.0)
    fake_habitat.navigable = lambda p: False
    assert sim.geodesic_distance("scan0", (0.0, 0.0), (3.0, 4.0)) == math.inf
    # the stage hit at 3 m counts, the object hit at 1 m does not
    assert sim.horizontal_ray_distance("scan0", (1.0, 2.0), math.pi / 2, 1.0) == pytest.approx(3.0)
    ray = sim.backend("scan0").rays[-1]
    np.testing.assert_allclose(ray.origin, [1.0, 1.0, -2.0])  # 1 m above the floor at (1, 2)
    np.testing.assert_allclose(ray.direction, [0.0, 0.0, -1.0], atol=1e-12)  # world +y


def test_rays_need_physics(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path, enable_physics=False)
    with pytest.raises(NotImplementedError, match="Bullet"):
        sim.horizontal_ray_distance("scan0", (0.0, 0.0), 0.0, 1.0)


def test_splits_and_scene_files(fake_habitat: types.ModuleType, tmp_path: Path) -> None:
    sim = _simulator(tmp_path)
    assert sim.scene_ids("train") == ["scan0"]
    assert sim.scene_ids("val") == ["scan1"]
    with pytest.raises(ValueError, match="unknown split"):
        sim.scene_ids("test")
    with pytest.raises(FileNotFoundError, match="scan1"):
        sim.backend("scan1")
    with pytest.raises(ValueError, match="never share"):
        HabitatSimulator(tmp_path, {"train": ["scan0"], "val": ["scan0"]})
    with pytest.raises(ValueError, match="Landmark-RxR"):
        HabitatSimulator(tmp_path, {"train": ["scan0"]}).episodes("scan0")


# --- on a real scene, where habitat-sim imports ---------------------------------------------------------------------


def test_protocol_on_a_real_scene() -> None:
    pytest.importorskip("habitat_sim")
    scene = Path(os.environ.get("BEACON_HABITAT_TEST_SCENE", "missing.glb"))
    if not scene.is_file():
        pytest.skip("set BEACON_HABITAT_TEST_SCENE to a scene mesh with its .navmesh (e.g. habitat-test-scenes)")
    scan = scene.stem
    sim = HabitatSimulator(scene.parent, {"test": [scan]}, scene_path="{scan}" + scene.suffix, image_size=32)
    try:
        assert isinstance(sim, Simulator)
        point = habitat_to_beacon(np.asarray(sim.backend(scan).pathfinder.get_random_navigable_point()))
        sim.set_level(scan, point[2])
        assert sim.floor_height(scan, point[:2]) == pytest.approx(point[2], abs=0.05)
        pose = Pose(float(point[0]), float(point[1]), 0.3)
        observation = sim.render(scan, pose)
        assert observation.rgb.shape == (4, 32, 32, 3) and observation.rgb.dtype == np.uint8
        assert observation.depth.shape == (4, 32, 32) and observation.depth.dtype == np.float32
        assert np.isfinite(observation.depth).all() and (observation.depth >= 0).all()
        assert (observation.depth > 0).any()
        assert sim.render(scan, pose, size=16).rgb.shape == (4, 16, 16, 3)
        grid = BEVGrid(extent_m=1.6, cell_m=0.2)
        traversable = sim.traversable_map(scan, pose, grid)
        assert traversable.shape == (grid.size, grid.size) and traversable.dtype == bool
        centre = grid.size // 2
        assert traversable[centre - 1 : centre + 1, centre - 1 : centre + 1].any()  # the cells around the agent
        assert sim.geodesic_distance(scan, point[:2], point[:2]) == pytest.approx(0.0, abs=1e-3)
        if sim.enable_physics:
            assert sim.horizontal_ray_distance(scan, point[:2], 0.0, 1.0) > 0.0
        assert sim.scene_ids("test") == [scan]
    finally:
        sim.close()

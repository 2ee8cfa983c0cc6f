"""The construction pipeline's pieces against hand-made observations and a fake simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from beacon.data.construction import (
    ConstructionConfig,
    occlusion_test,
    region_mask,
    rejection_reason,
    traversability_estimate,
    visible_pedestrians,
)
from beacon.geometry import BEVGrid, rig, unproject_depth
from beacon.sim.protocol import Episode, Observation, Pose
from tests.geometry.test_geodesic import naive_dijkstra

SIZE = 64


def wall_observation(wall_x: float) -> Observation:
    """A front camera at 1.25 m over a floor, facing a wall at x = wall_x; z-depth rendered by hand per pixel."""
    intrinsics, cam_to_agent = rig(num_views=1, height_m=1.25, size=(SIZE, SIZE))
    f = SIZE / 2
    depth = np.zeros((1, SIZE, SIZE), dtype=np.float32)
    instance = np.zeros((1, SIZE, SIZE), dtype=np.int32)
    for v in range(SIZE):
        down = (v + 0.5 - f) / f  # camera y per unit z: the ray drops `down` metres per metre forward
        floor = 1.25 / down if down > 0 else math.inf
        if floor < wall_x:
            depth[0, v, :], instance[0, v, :] = floor, -2
        else:
            depth[0, v, :], instance[0, v, :] = wall_x, 7
    return Observation(
        np.zeros((1, SIZE, SIZE, 3), np.uint8),
        depth,
        intrinsics.numpy(),
        cam_to_agent.numpy(),
        instance,
        {7: "wall", -2: "floor"},
    )


def test_occlusion_by_depth_consistency() -> None:
    observation = wall_observation(4.0)
    assert occlusion_test(np.array([2.5, 0.0]), observation) == (False, "")  # on the visible floor
    assert occlusion_test(np.array([3.95, 0.0]), observation) == (False, "")  # within the 0.1 m margin
    assert occlusion_test(np.array([5.0, 0.0]), observation) == (True, "wall")  # behind the wall
    assert occlusion_test(np.array([-3.0, 0.0]), observation) == (True, "out_of_view")  # behind the camera
    assert occlusion_test(np.array([0.5, 0.0]), observation) == (True, "out_of_view")  # below the field of view


def test_invalid_depth_hides_nothing() -> None:
    observation = wall_observation(4.0)
    observation.depth[:] = 0.0
    assert occlusion_test(np.array([5.0, 0.0]), observation) == (False, "")


class FakeSimulator:
    """Flat floor; a wall along x = 3 from y = −1 to y = 1; a step up of 0.6 m for y > 4."""

    def floor_height(self, scene_id, xy):
        return 0.6 if xy[1] > 4 else 0.0

    def horizontal_ray_distance(self, scene_id, origin_xy, angle, height):
        dx, dy = math.cos(angle), math.sin(angle)
        if dx <= 1e-9:
            return math.inf
        t = (3.0 - origin_xy[0]) / dx
        return t if t > 0 and abs(origin_xy[1] + t * dy) <= 1.0 else math.inf


@pytest.mark.parametrize(
    ("target", "reason"),
    [
        ((2.0, 0.0), None),
        ((5.0, 0.0), "needs_exploration"),
        ((5.0, 3.0), None),
        ((1.0, 5.0), "height_change"),
        ((7.0, 0.0), "outside_extent"),
        ((0.0, -6.5), "outside_extent"),
    ],
)
def test_filters(target, reason) -> None:
    episode = Episode("s", Pose(0.0, 0.0, 0.0), "go", target)
    assert rejection_reason(FakeSimulator(), episode, ConstructionConfig(grid=BEVGrid(6.4, 0.2))) == reason


def test_region_is_the_geodesic_ball_of_radius_r() -> None:
    grid = BEVGrid(3.2, 0.2)
    rng = np.random.default_rng(3)
    traversable = rng.random((grid.size, grid.size)) > 0.2
    target = np.array([0.3, -0.5])
    mask = region_mask(traversable, target, grid, 1.0)
    i = math.ceil((grid.extent_m - target[0]) / grid.cell_m) - 1
    j = math.ceil((grid.extent_m - target[1]) / grid.cell_m) - 1
    traversable[i, j] = True  # make the check independent of snapping
    expected = naive_dijkstra(traversable, (i, j), grid.cell_m) <= 1.0 + 1e-9
    assert np.array_equal(region_mask(traversable, target, grid, 1.0), expected)
    assert mask is not None and mask.any()


def test_region_snaps_to_a_nearby_traversable_cell_or_gives_up() -> None:
    grid = BEVGrid(1.0, 0.25)
    traversable = np.zeros((8, 8), dtype=bool)
    traversable[3, 5] = True
    assert region_mask(traversable, np.array([0.1, 0.1]), grid, 1.0, snap_radius_m=0.5)[3, 5]
    assert region_mask(traversable, np.array([0.9, 0.9]), grid, 1.0, snap_radius_m=0.3) is None


def test_traversability_estimate_from_a_wall_view() -> None:
    grid = BEVGrid(6.4, 0.2)
    observation = wall_observation(2.0)  # near enough for floor points every few centimetres up to the wall
    config = ConstructionConfig(grid=grid)
    column = grid.size // 2  # cell centre y = −0.1

    def row(x: float) -> int:
        return math.ceil((grid.extent_m - x) / grid.cell_m) - 1

    estimate = traversability_estimate([(observation, Pose(0.0, 0.0, 0.0))], Pose(0.0, 0.0, 0.0), config)
    assert estimate[row(1.5), column]  # floor seen in front of the wall
    assert not estimate[row(1.9), column]  # floor seen, but within the agent radius of the wall
    assert not estimate[row(2.1), column]  # the wall itself
    assert not estimate[row(3.0), column]  # never seen
    # Seen from a pose 1 m ahead and turned around, the same floor lands behind the reference pose.
    turned = traversability_estimate([(observation, Pose(1.0, 0.0, math.pi))], Pose(0.0, 0.0, 0.0), config)
    assert turned[row(-0.5), column] and not turned[row(1.5), column]


def _estimate_view_by_view(views, reference: Pose, config: ConstructionConfig) -> np.ndarray:
    """traversability_estimate written out one view at a time with the Pose methods (the test's reference)."""
    grid = config.grid
    free = np.zeros((grid.size, grid.size), dtype=bool)
    blocked = np.zeros_like(free)
    for observation, pose in views:
        depth = torch.as_tensor(observation.depth)
        points = unproject_depth(
            depth, torch.as_tensor(observation.intrinsics), torch.as_tensor(observation.cam_to_agent)
        )
        points = points[depth > 0].numpy().astype(np.float64)
        xy = reference.world_to_agent(pose.agent_to_world(points[:, :2]))
        for (x, y), z in zip(xy, points[:, 2], strict=True):
            cell = tuple(int(c) for c in grid.xy_to_cell(torch.tensor([x, y], dtype=torch.float64)))
            if not bool(grid.cell_in_bounds(torch.tensor(cell))):
                continue
            if abs(z) <= config.floor_tolerance_m:
                free[cell] = True
            elif z <= config.obstacle_max_height_m:
                blocked[cell] = True
    radius = math.ceil(config.agent_radius_m / grid.cell_m - 1e-9)
    near = np.zeros_like(blocked)
    for i, j in np.argwhere(blocked):
        for di in range(-radius, radius + 1):
            for dj in range(-radius, radius + 1):
                if di * di + dj * dj <= radius * radius and 0 <= i + di < grid.size and 0 <= j + dj < grid.size:
                    near[i + di, j + dj] = True
    return free & ~near


def test_traversability_estimate_of_many_poses_and_two_image_sizes_is_each_views_evidence_together() -> None:
    from beacon.sim.procedural.renderer import RigSpec
    from beacon.sim.procedural.simulator import ProceduralSimulator

    sim = ProceduralSimulator(seed=5, scenes={"train": 1, "val": 1}, rig=RigSpec(size=32), pedestrians=(2, 3))
    group = next(sim.episodes("train-0000"))
    start = group[0].start
    shots = [(pose, step) for episode in group for pose, step in episode.window]
    views = [(sim.render("train-0000", start, group[0].timestep), start)]
    views += list(zip(sim.render_many("train-0000", shots, 16), [pose for pose, _ in shots], strict=True))
    config = ConstructionConfig(grid=BEVGrid(6.4, 0.2))
    estimate = traversability_estimate(views, start, config)
    assert np.array_equal(estimate, _estimate_view_by_view(views, start, config))
    assert 20 < int(estimate.sum()) < estimate.size  # evidence from several poses, not an empty or full map


def test_visible_pedestrians_are_the_mean_floor_position_of_each_pedestrians_pixels() -> None:
    observation = wall_observation(3.0)
    observation.instance[0, 40:44, 10:13] = 11  # a pedestrian standing on the floor's pixels there
    observation.instance[0, 50:52, 30:40] = 4  # another
    observation.instance_classes.update({11: "pedestrian", 4: "pedestrian", 9: "pedestrian"})  # 9 is not in view
    points = unproject_depth(
        torch.as_tensor(observation.depth),
        torch.as_tensor(observation.intrinsics),
        torch.as_tensor(observation.cam_to_agent),
    )
    expected = [points[observation.instance == i][:, :2].mean(dim=0).tolist() for i in (4, 11)]  # ascending id
    assert visible_pedestrians(observation) == expected
    observation.instance_classes.update({11: "furniture", 4: "furniture"})
    assert visible_pedestrians(observation) == []


def test_invalid_rendered_depth_is_zeroed_and_counted_by_the_pipeline() -> None:
    from beacon.data.construction import ConstructionConfig, construct_observation
    from beacon.sim.procedural.simulator import ProceduralSimulator

    class BrokenDepth(ProceduralSimulator):
        """Every render gets one NaN, one infinite and one negative depth value, as a faulty sensor might give."""

        renders = 0

        @staticmethod
        def broken(observation):
            observation.depth[0, 0, :3] = (np.nan, np.inf, -2.0)
            BrokenDepth.renders += 1
            return observation

        def render(self, *args, **kwargs):
            return self.broken(super().render(*args, **kwargs))

        def render_many(self, *args, **kwargs):
            return [self.broken(o) for o in super().render_many(*args, **kwargs)]

    sim = BrokenDepth(scenes={"train": 1, "val": 1})
    scene_id = sim.scene_ids("train")[0]
    for group in sim.episodes(scene_id):
        BrokenDepth.renders = 0
        constructed, _ = construct_observation(sim, group, ConstructionConfig(grid=BEVGrid(6.4, 0.2)), image_size=32)
        if constructed is not None:
            break
    assert constructed is not None and BrokenDepth.renders > 1  # the observation and its window
    assert constructed.invalid_depth == 3 * BrokenDepth.renders
    assert np.isfinite(constructed.observation.depth).all() and (constructed.observation.depth >= 0).all()


def test_category_map_numbers_each_instance_by_the_catalogue_and_refuses_unknown_names() -> None:
    from beacon.data.construction import CATEGORY_NAMES, category_map

    instance = np.array([[[3, 3, 7], [-1, 9, 7]]], dtype=np.int32)  # one 2 × 3 view
    observation = Observation(
        rgb=np.zeros((1, 2, 3, 3), np.uint8),
        depth=np.ones((1, 2, 3), np.float32),
        intrinsics=np.eye(3)[None],
        cam_to_agent=np.eye(4)[None],
        instance=instance,
        instance_classes={3: "furniture", 7: "furniture", 9: "wall"},
        instance_categories={3: "sofa", 7: "lamp"},
    )
    sofa, lamp = 1 + CATEGORY_NAMES.index("sofa"), 1 + CATEGORY_NAMES.index("lamp")
    expected = np.array([[[sofa, sofa, lamp], [0, 0, lamp]]], dtype=np.uint8)
    assert np.array_equal(category_map(observation), expected)
    observation.instance_categories = {3: "throne"}
    with pytest.raises(ValueError, match="throne"):
        category_map(observation)
    observation.instance = None  # a simulator without instance ids: every pixel 0
    assert not category_map(observation).any()

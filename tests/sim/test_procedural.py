"""The procedural world: houses, furniture, pedestrians, renderer and instructions."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from beacon.sim.procedural import ProceduralSimulator
from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS, first_named_category, named_categories
from beacon.sim.procedural.instructions import FAMILY, template_count
from beacon.sim.procedural.renderer import Renderer, RigSpec, _outside_tiles
from beacon.sim.procedural.scene import AGENT_RADIUS, generate_scene
from beacon.sim.protocol import Pose, Simulator


def test_catalogue_sizes() -> None:
    assert len(CATEGORIES) >= 10 and len(COLOURS) >= 8 and template_count() >= 40
    assert set(FAMILY.values()) == {"landmark", "ego", "layout"}
    tall = [c for c in CATEGORIES if c.height[0] >= 1.5]
    assert tall, "tall pieces are needed to occlude"


@pytest.mark.parametrize("seed", range(12))
def test_houses_are_connected_and_furnished(seed: int) -> None:
    scene = generate_scene(seed)
    assert 2 <= len(scene.rooms) <= 6
    assert len(scene.objects) >= 2
    free = scene.world_grid(0.1)
    # Every room's free cells are reachable from every other room's: a flood fill over the free grid.
    from scipy.ndimage import label

    labels, _ = label(free, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.ravel())[1:]
    assert sizes.max() / sizes.sum() > 0.9, "most free space forms one connected component"


def test_determinism() -> None:
    a, b = generate_scene(5), generate_scene(5)
    assert [o.name for o in a.objects] == [o.name for o in b.objects]
    assert np.array_equal(a.static.box_min, b.static.box_min)
    assert np.array_equal(a.pedestrians[0].positions, b.pedestrians[0].positions)


@pytest.mark.parametrize("seed", range(6))
def test_pedestrians_move_without_collisions(seed: int) -> None:
    scene = generate_scene(seed, num_pedestrians=(3, 4), timesteps=8)
    assert scene.pedestrians
    moved = False
    for t in range(8):
        positions = scene.pedestrian_positions(t)
        clearance = scene.static_clearance(positions)
        assert (clearance > scene.pedestrians[0].radius).all(), "a pedestrian stands inside structure"
        gaps = np.linalg.norm(positions[:, None] - positions[None], axis=2) + np.eye(len(positions)) * 1e9
        assert gaps.min() > 2 * scene.pedestrians[0].radius, "two pedestrians overlap"
        moved |= t > 0 and not np.allclose(positions, scene.pedestrian_positions(t - 1))
    assert moved


def test_renderer_depth_of_a_wall_by_hand() -> None:
    scene = generate_scene(1)
    room = scene.rooms[0]
    # Stand in the room's free space and look at the wall at x = room.x0 (yaw π): centre pixels see it at
    # z-depth = distance to the wall face, unless furniture is in between; pick a free line of sight.
    renderer = Renderer(scene, RigSpec(size=32))
    for y in np.linspace(room.y0 + 0.5, room.y1 - 0.5, 15):
        x = room.x0 + 1.5
        if not scene.is_free(np.array([[x, y]]), 0.4)[0]:
            continue
        observation = renderer.render(Pose(x, float(y), np.pi))
        centre = observation.depth[0, 12:16, 15:17]  # above the horizon, near the optical axis
        wall_face = x - (room.x0 + 0.06)
        hit = observation.instance[0, 12:16, 15:17]
        if (np.vectorize(lambda i: scene.instance_classes.get(int(i)))(hit) == "wall").all():
            assert np.allclose(centre, wall_face, atol=1e-3)
            return
    pytest.skip("no clear line of sight to the wall in this scene")


def _free_poses(scene, count: int) -> list[Pose]:
    free = np.argwhere(scene.world_grid(0.1))
    return [Pose(*((free[(k * len(free)) // count + 3] + 0.5) * 0.1).tolist(), 0.7 + 1.3 * k) for k in range(count)]


@pytest.mark.parametrize(("size", "tile"), [(96, 24), (40, 14), (24, 12)])  # (40, 14): tiles overhang the image
def test_tiled_rendering_equals_the_reference(size: int, tile: int) -> None:
    scene = generate_scene(1)  # 4 static cylinders and 8 pedestrian ones
    pose = _free_poses(scene, 3)[1]
    reference = Renderer(scene, RigSpec(size=size), tile=None).render(pose, timestep=2)
    tiled = Renderer(scene, RigSpec(size=size), tile=tile).render(pose, timestep=2)
    assert np.array_equal(reference.rgb, tiled.rgb)
    assert np.array_equal(reference.depth, tiled.depth)
    assert np.array_equal(reference.instance, tiled.instance)


@pytest.mark.parametrize("pairs", [1, 4096])  # 1: every tile its own pass; 4096: passes of a few tiles
def test_tiles_traced_in_passes_of_any_size_give_the_reference_images(pairs: int, monkeypatch) -> None:
    scene = generate_scene(1)
    pose = _free_poses(scene, 3)[2]
    reference = Renderer(scene, RigSpec(size=40), tile=None).render(pose, timestep=1)
    monkeypatch.setattr(Renderer, "PAIRS_PER_PASS", pairs)
    tiled = Renderer(scene, RigSpec(size=40), tile=14).render(pose, timestep=1)
    for name in ("rgb", "depth", "instance"):
        assert np.array_equal(getattr(reference, name), getattr(tiled, name)), name


def test_tracing_passes_hold_every_tile_once_in_order_of_what_they_see_within_the_budget() -> None:
    renderer = Renderer(generate_scene(1), RigSpec(size=24))
    generator = torch.Generator().manual_seed(0)
    seen = torch.randint(0, 30, (300,), generator=generator) * (torch.rand(300, generator=generator) < 0.7)
    order, chunks = renderer._passes(seen, rays=100)
    assert sorted(order.tolist()) == list(range(300)) and sum(chunks) == 300
    counts = seen[order].tolist()
    assert counts == sorted(counts)
    passes, start = [], 0
    for size in chunks:
        passes.append(counts[start : start + size])
        start += size
    for k, held in enumerate(passes):
        assert len(held) == 1 or len(held) * 100 * max(held) <= Renderer.PAIRS_PER_PASS
        assert len(held) * 100 <= Renderer.RAYS_PER_PASS
        for i in range(1, len(held)):  # padding the tiles before to a tile's count costs less than a pass
            assert i * 100 * (held[i] - held[i - 1]) <= Renderer.PASS_OVERHEAD_PAIRS
        if k + 1 < len(passes) and passes[k + 1][0] == held[-1]:  # equal counts are split only by the budget
            full = (len(held) + 1) * 100 * held[-1] > Renderer.PAIRS_PER_PASS
            assert full or (len(held) + 1) * 100 > Renderer.RAYS_PER_PASS


def test_tile_culling_drops_a_primitive_exactly_when_its_corners_all_lie_outside_one_plane() -> None:
    generator = torch.Generator().manual_seed(3)
    cameras, primitives, count = 3, 60, 4
    # Small boxes seen at tangents across the tiles' edges, some straddling the camera plane, some behind it.
    depth = torch.rand(cameras, primitives, 1, generator=generator) * 4.5 - 0.5
    tangents = torch.rand(cameras, primitives, 2, generator=generator) * 3.0 - 1.5
    centre = torch.cat([tangents * depth.abs(), depth], dim=2)
    corners = centre[:, :, None] + (torch.rand(cameras, primitives, 8, 3, generator=generator) - 0.5) * 0.2
    tan_x = torch.sort(torch.randn(cameras, count + 1, generator=generator), dim=1).values
    tan_y = torch.sort(torch.randn(cameras, count + 1, generator=generator), dim=1).values
    outside = _outside_tiles(corners, tan_x, tan_y)
    assert outside.shape == (cameras * count * count, primitives)
    expected = torch.zeros_like(outside)
    for c in range(cameras):
        for row in range(count):
            for column in range(count):
                tile = (c * count + row) * count + column
                for n in range(primitives):
                    x, y, z = corners[c, n].unbind(dim=1)
                    expected[tile, n] = bool(
                        (z <= 1e-4).all()
                        or (x - tan_x[c, column] * z < 0).all()
                        or (x - tan_x[c, column + 1] * z > 0).all()
                        or (y - tan_y[c, row] * z < 0).all()
                        or (y - tan_y[c, row + 1] * z > 0).all()
                    )
    assert torch.equal(outside, expected)
    assert 0 < int(outside.sum()) < outside.numel()  # both outcomes occur
    assert _outside_tiles(corners[:, :0], tan_x, tan_y).shape == (cameras * count * count, 0)  # no primitives


@pytest.mark.parametrize("tile", [14, None])
def test_render_many_gives_the_images_of_one_render_per_shot(tile: int | None) -> None:
    scene = generate_scene(1)
    renderer = Renderer(scene, RigSpec(size=24), tile=tile)
    shots = [(pose, k % 3) for k, pose in enumerate(_free_poses(scene, 5))]  # pedestrians move between timesteps
    together = renderer.render_many(shots)
    assert len(together) == len(shots) and renderer.render_many([]) == []
    for (pose, timestep), observation in zip(shots, together, strict=True):
        alone = renderer.render(pose, timestep)
        for name in ("rgb", "depth", "instance"):
            assert np.array_equal(getattr(observation, name), getattr(alone, name)), name
    for observation, depth_only in zip(together, renderer.render_many(shots, depth_only=True), strict=True):
        assert np.array_equal(depth_only.depth, observation.depth) and (observation.depth > 0).all()
        assert depth_only.rgb.shape == observation.rgb.shape and not depth_only.rgb.any()
        assert depth_only.instance is None
        np.testing.assert_array_equal(depth_only.cam_to_agent, observation.cam_to_agent)


def _naive_ray(scene, timestep: int, origin: np.ndarray, direction: np.ndarray):
    """One ray in float64 against every primitive, one at a time -> (t, instance, base colour, normal, pattern)."""
    from beacon.sim.procedural.layout import WALL_HEIGHT
    from beacon.sim.procedural.renderer import CEILING_INSTANCE, FLOOR_INSTANCE

    s = scene.static
    best = (np.inf, -1, np.zeros(3), np.zeros(3), 0)
    for k in range(len(s.box_min)):
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = (s.box_min[k] - origin) / direction, (s.box_max[k] - origin) / direction
        entry, leave = np.minimum(t0, t1), np.maximum(t0, t1)
        t_in, axis = entry.max(), int(entry.argmax())
        if leave.min() >= t_in > 1e-4 and t_in < best[0]:
            normal = np.zeros(3)
            normal[axis] = -np.sign(direction[axis])
            best = (t_in, s.box_instance[k], s.box_colour[k], normal, s.box_pattern[k])
    centre, radius, z, colour, instance = scene.pedestrian_primitives(timestep)
    cylinders = zip(
        np.concatenate([s.cyl_center, centre]),
        np.concatenate([s.cyl_radius, radius]),
        np.concatenate([s.cyl_z, z]),
        np.concatenate([s.cyl_colour, colour]),
        np.concatenate([s.cyl_instance, instance]),
        np.concatenate([s.cyl_pattern, np.zeros(len(radius), dtype=int)]),
        strict=True,
    )
    for c, r, (bottom, top), rgb, inst, pattern in cylinders:
        offset, d = origin[:2] - c, direction[:2]
        a, b, cc = d @ d, 2 * d @ offset, offset @ offset - r * r
        if b * b - 4 * a * cc >= 0:
            t = (-b - np.sqrt(b * b - 4 * a * cc)) / (2 * a)
            if t > 1e-4 and bottom <= origin[2] + t * direction[2] <= top and t < best[0]:
                normal = np.append(origin[:2] + t * d - c, 0.0)
                best = (t, inst, rgb, normal / np.linalg.norm(normal), pattern)
        t = (top - origin[2]) / direction[2]
        if t > 1e-4 and np.sum((origin[:2] + t * direction[:2] - c) ** 2) <= r * r and t < best[0]:
            best = (t, inst, rgb, np.array([0.0, 0.0, 1.0]), pattern)
    for height, inst, up in ((0.0, FLOOR_INSTANCE, 1.0), (WALL_HEIGHT, CEILING_INSTANCE, -1.0)):
        t = (height - origin[2]) / direction[2]
        if t > 1e-4 and t < best[0]:
            point = origin + t * direction
            room = int(scene.room_at(point[None, :2])[0])
            floor = scene.floor_colours[room] if room >= 0 else np.full(3, 0.4)
            rgb = floor if inst == FLOOR_INSTANCE else np.array([0.92, 0.92, 0.9])
            best = (t, inst, rgb, np.array([0.0, 0.0, up]), 3 if inst == FLOOR_INSTANCE else 0)
    return best


def test_renderer_agrees_with_a_naive_ray_caster_on_sampled_pixels() -> None:
    import torch

    from beacon.geometry import pixel_rays, rig
    from beacon.sim.procedural.renderer import AMBIENT, LIGHT, _texture

    scene, size, timestep = generate_scene(1), 48, 1
    pose = _free_poses(scene, 3)[0]
    observation = Renderer(scene, RigSpec(size=size)).render(pose, timestep)
    intrinsics, cam_to_agent = rig(4, 90.0, 1.25, (size, size))
    rays = pixel_rays(size, size, intrinsics).double().numpy()
    yaw = np.array([[np.cos(pose.yaw), -np.sin(pose.yaw), 0], [np.sin(pose.yaw), np.cos(pose.yaw), 0], [0, 0, 1]])
    origin = np.array([pose.x, pose.y, 1.25])
    pixels = np.random.default_rng(0).integers(0, [4, size, size], size=(80, 3))
    kinds = set()
    for v, row, column in pixels:
        direction = yaw @ cam_to_agent[v, :3, :3].double().numpy() @ rays[v, row, column]
        t, instance, base, normal, pattern = _naive_ray(scene, timestep, origin, direction)
        kinds.add(scene.instance_classes.get(int(instance), int(instance)))
        assert observation.instance[v, row, column] == instance
        assert observation.depth[v, row, column] == pytest.approx(t, abs=1e-4)
        point = torch.tensor(origin + t * direction, dtype=torch.float32)[None]
        texture = float(_texture(torch.tensor([int(pattern)]), point)[0])
        light = AMBIENT + (1 - AMBIENT) * abs(normal @ LIGHT.double().numpy())
        expected = np.round(np.clip(np.asarray(base) * light * texture, 0, 1) * 255)
        assert np.abs(observation.rgb[v, row, column].astype(int) - expected).max() <= 1
    assert {"wall", "furniture", -2, -3} <= kinds  # walls, furniture, the floor and the ceiling were sampled


def test_simulator_protocol_splits_and_episodes() -> None:
    sim = ProceduralSimulator(scenes={"train": 3, "val": 2}, observations_per_scene={"train": 2, "val": 1})
    assert isinstance(sim, Simulator)
    train, val = sim.scene_ids("train"), sim.scene_ids("val")
    assert not set(train) & set(val)
    assert sim.scene(train[0]).seed != sim.scene(val[0]).seed
    groups = list(sim.episodes(train[0]))
    assert len(groups) == 2
    for group in groups:
        starts = {(e.start.x, e.start.y, e.start.yaw, e.timestep) for e in group}
        assert len(starts) == 1, "a group shares one observation"
        targets = np.array([e.target_xy for e in group])
        gaps = np.linalg.norm(targets[:, None] - targets[None], axis=2) + np.eye(len(group)) * 1e9
        assert gaps.min() >= 1.0, "language matters: different instructions, different targets"
        scene = sim.scene(group[0].scene_id)
        assert scene.is_free(targets, AGENT_RADIUS).all(), "targets lie in traversable free space"
        for episode in group:
            if episode.meta["family"] == "landmark":
                swap = episode.meta["counterfactual"]
                assert swap and swap["instruction"] != episode.instruction
                assert np.linalg.norm(np.array(swap["target_xy"]) - np.array(episode.target_xy)) >= 1.0
            assert len(episode.window) == 2


def test_landmark_probes_name_an_absent_object_and_list_every_objects_target() -> None:
    sim = ProceduralSimulator(scenes={"train": 4, "val": 1}, observations_per_scene={"train": 3, "val": 1})
    landmarks = [
        (sim.scene(e.scene_id), e)
        for scene_id in sim.scene_ids("train")
        for group in sim.episodes(scene_id)
        for e in group
        if e.meta["family"] == "landmark"
    ]
    assert landmarks
    for scene, episode in landmarks:
        corrupted = episode.meta["corrupted"]
        names = {o.name for o in scene.objects}
        words = {o.category for o in scene.objects} | {o.colour for o in scene.objects}
        absent = corrupted["reference"].split(" and ")
        assert len(absent) == len(episode.meta["referred"]) and not set(absent) & names
        assert all(reference in corrupted["instruction"] for reference in absent)
        assert not any(name in corrupted["instruction"] for name in names), "the corrupted words name nothing there"
        # Only the referring words changed: the rest of the sentence is the original's, word for word.
        kept = [w for w in episode.instruction.split() if w not in words]
        replaced = {w for reference in absent for w in reference.split()}
        assert [w for w in corrupted["instruction"].split() if w not in replaced] == kept
        # A random-object guesser's choices include the true target (the referred object is referable).
        alternatives = np.array(episode.meta["alternatives"])
        assert alternatives.ndim == 2 and alternatives.shape[1] == 2
        assert np.linalg.norm(alternatives - np.array(episode.target_xy), axis=1).min() < 1e-9
        # The referred objects' centres are the named objects' footprint centres (one per name; the swap's too).
        for meta in (episode.meta, episode.meta["counterfactual"]):
            assert len(meta["referred_xy"]) == len(meta["referred"])
            for name, xy in zip(meta["referred"], meta["referred_xy"], strict=True):
                assert any(np.allclose(xy, o.center) for o in scene.objects if o.name == name)
        if episode.meta["relation"] in ("behind", "past"):
            # behind / past the object: the target is further out than the object, on the far side of it
            start = np.array([episode.start.x, episode.start.y])
            to_object = np.array(episode.meta["referred_xy"][0]) - start
            to_target = np.array(episode.target_xy) - start
            assert to_target @ to_object > to_object @ to_object


def test_traversable_map_matches_clearance() -> None:
    sim = ProceduralSimulator(scenes={"train": 1, "val": 1})
    scene_id = sim.scene_ids("train")[0]
    scene = sim.scene(scene_id)
    from beacon.geometry import BEVGrid

    grid = BEVGrid(3.2, 0.2)
    pose = Pose(scene.layout.width / 2, scene.layout.depth / 2, 0.4)
    traversable = sim.traversable_map(scene_id, pose, grid)
    # Independent: rotate each cell centre into the world by hand and ask for clearance.
    i, j = 3, 11
    x, y = grid.extent_m - (i + 0.5) * grid.cell_m, grid.extent_m - (j + 0.5) * grid.cell_m
    world = (pose.x + np.cos(0.4) * x - np.sin(0.4) * y, pose.y + np.sin(0.4) * x + np.cos(0.4) * y)
    assert traversable[i, j] == (scene.static_clearance(np.array([world]))[0] > AGENT_RADIUS)


def test_category_maps_label_each_pixel_with_the_category_of_the_object_it_lands_in() -> None:
    import torch

    from beacon.data.construction import CATEGORY_NAMES, category_map
    from beacon.geometry import unproject_depth

    scene = generate_scene(4)
    free = np.argwhere(scene.world_grid(0.1))
    xy = (free[len(free) // 2] + 0.5) * 0.1
    pose = Pose(float(xy[0]), float(xy[1]), 0.3)
    observation = Renderer(scene, RigSpec(size=48)).render(pose)
    categories = category_map(observation)
    assert categories.shape == observation.depth.shape and categories.dtype == np.uint8
    assert (categories > 0).any()
    points = unproject_depth(
        torch.as_tensor(observation.depth),
        torch.as_tensor(observation.intrinsics),
        torch.as_tensor(observation.cam_to_agent),
    ).numpy()
    for value in np.unique(categories[categories > 0]):
        name = CATEGORY_NAMES[value - 1]
        world = pose.agent_to_world(points[categories == value][:, :2])
        height = points[categories == value][:, 2]
        inside = np.zeros(len(world), dtype=bool)
        for obj in (o for o in scene.objects if o.category == name):
            inside |= (
                (world[:, 0] >= obj.x0 - 0.02)
                & (world[:, 0] <= obj.x1 + 0.02)
                & (world[:, 1] >= obj.y0 - 0.02)
                & (world[:, 1] <= obj.y1 + 0.02)
                & (height <= obj.height + 0.02)
            )
        assert inside.all(), f"{name}: {int((~inside).sum())} of {len(inside)} pixels outside every {name}"
    # the rest is floor, wall, ceiling or a pedestrian
    rest = {
        observation.instance_classes.get(int(i), "nothing") for i in np.unique(observation.instance[categories == 0])
    }
    assert rest <= {"floor", "wall", "ceiling", "pedestrian", "nothing"}


@pytest.mark.parametrize("horizon", [0.3, 1.0])
@pytest.mark.parametrize("points_over", ["a patch", "the house"])
def test_a_clearance_within_a_horizon_is_exact_and_one_beyond_stays_beyond(horizon: float, points_over: str) -> None:
    scene = generate_scene(3)
    rng = np.random.default_rng(0)
    if points_over == "a patch":  # far footprints are left out
        centre = rng.uniform(0, [scene.layout.width, scene.layout.depth])
        points = centre + rng.uniform(-2.5, 2.5, (400, 2))
    else:  # a grid over the whole house, as a traversable map asks
        x, y = np.meshgrid(np.linspace(0, scene.layout.width, 40), np.linspace(0, scene.layout.depth, 30))
        points = np.stack([x.ravel(), y.ravel()], axis=1)
    everything = scene.static_clearance(points)
    within = scene.static_clearance(points, horizon=horizon)
    near = everything <= horizon
    assert near.any() and (~near).any()
    np.testing.assert_array_equal(within[near], everything[near])
    assert (within[~near] > horizon).all()
    np.testing.assert_array_equal(scene.is_free(points, horizon), everything > horizon)


@pytest.mark.parametrize("radius", [0.18, 0.35])
def test_free_is_a_clearance_beyond_the_radius_at_the_edges_of_every_footprint(radius: float) -> None:
    """is_free measures a footprint only near it; at points a hair inside and outside the radius from each
    footprint's edges and corner, 1 mm beyond it, and random points, it must still say what the full clearance says;
    a radius that is not a distance is refused."""
    scene = generate_scene(4)
    s = scene.static
    rng = np.random.default_rng(1)
    points = [rng.uniform(0, [scene.layout.width, scene.layout.depth], (3000, 2))]
    for lo, hi in zip(s.box_min[:, :2], s.box_max[:, :2], strict=True):
        middle = (lo + hi) / 2
        for off in (radius - 1e-9, radius, radius + 1e-9, radius + 1e-3):
            points.append([[lo[0] - off, middle[1]], [hi[0] + off, middle[1]], [middle[0], hi[1] + off]])
            points.append(hi + off / np.sqrt(2))  # beyond the corner, along its diagonal
    for centre, r in zip(s.cyl_center, s.cyl_radius, strict=True):
        for off in (radius - 1e-9, radius + 1e-9):
            points.append(centre + (r + off) * np.array([[1.0, 0.0], [0.6, 0.8], [0.0, -1.0]]))
    points = np.concatenate([np.atleast_2d(p) for p in points])
    expected = scene.static_clearance(points) > radius
    assert expected.any() and (~expected).any()
    np.testing.assert_array_equal(scene.is_free(points, radius), expected)
    with pytest.raises(ValueError, match="radius"):
        scene.is_free(points, float("nan"))


def test_a_weighted_draw_is_the_draw_of_rng_choice_with_those_weights() -> None:
    from beacon.sim.procedural.simulator import cumulative_weights, weighted_draw

    options = ["ahead", "left", "behind", "between", "past"]
    weights = np.array([5.0, 1.0, 0.5, 2.0, 3.0])
    weights /= weights.sum()
    ours, numpy_own = np.random.default_rng(7), np.random.default_rng(7)
    cdf = cumulative_weights(weights)
    drawn = [weighted_draw(ours, options, cdf) for _ in range(2000)]
    assert drawn == [str(numpy_own.choice(options, p=weights)) for _ in range(2000)]
    assert ours.random() == numpy_own.random()  # the generators are left in the same state
    assert drawn.count("ahead") > 5 * drawn.count("behind")  # the weights say 10 times


def test_the_first_named_category_is_the_earliest_whole_word_match() -> None:
    assert first_named_category("go between the red armchair and the chair") == "armchair"
    assert first_named_category("stand left of the black tv stand") == "tv stand"
    assert first_named_category("turn left and move forward 2 meters") is None


def test_named_categories_lists_every_whole_word_match_in_order() -> None:
    assert named_categories("go between the red armchair and the chair") == ["armchair", "chair"]
    assert named_categories("walk between the lamp and the black tv stand") == ["lamp", "tv stand"]
    assert named_categories("stand between the red chair and the blue chair") == ["chair", "chair"]
    assert named_categories("stand behind the sofa") == ["sofa"]
    assert named_categories("turn around") == []

"""A procedural scene: layout, furniture, pedestrians, and its static geometry as render primitives.

Everything is deterministic from the seed. Static structure (walls, furniture) is a list of axis-aligned boxes and
vertical cylinders; pedestrians are pairs of cylinders (legs, torso) whose positions depend on the timestep.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from beacon.sim.procedural.catalogue import CATEGORIES, CATEGORY_BY_NAME, COLOURS, Category
from beacon.sim.procedural.layout import WALL_HEIGHT, Layout, Room, generate_layout
from beacon.sim.procedural.pedestrians import Pedestrian, simulate_pedestrians

AGENT_RADIUS = 0.18
FURNITURE_CLEARANCE = 0.55  # free gap kept between pieces so the agent can pass
DOOR_KEEP_OUT = 0.9


@dataclass
class SceneObject:
    """A furniture piece: footprint box (x0, y0, x1, y1), height, category, colour name, room index."""

    index: int
    category: str
    colour: str
    x0: float
    y0: float
    x1: float
    y1: float
    height: float
    room: int

    @property
    def center(self) -> np.ndarray:
        return np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2])

    @property
    def half_size(self) -> np.ndarray:
        return np.array([(self.x1 - self.x0) / 2, (self.y1 - self.y0) / 2])

    @property
    def name(self) -> str:
        return f"{self.colour} {self.category}"


def furniture_instance(layout: Layout, obj: SceneObject) -> int:
    """The instance id of a furniture piece in the renders (after the walls' ids)."""
    return len(layout.walls) + obj.index


@dataclass
class Primitives:
    """Render primitives. Boxes: min/max (N, 3). Cylinders: centre (M, 2), radius, z range (M,). Each has a linear
    RGB colour, a texture pattern id and an instance id (index into ``Scene.instance_classes``)."""

    box_min: np.ndarray
    box_max: np.ndarray
    box_colour: np.ndarray
    box_pattern: np.ndarray
    box_instance: np.ndarray
    cyl_center: np.ndarray
    cyl_radius: np.ndarray
    cyl_z: np.ndarray
    cyl_colour: np.ndarray
    cyl_pattern: np.ndarray
    cyl_instance: np.ndarray


@dataclass
class Scene:
    seed: int
    layout: Layout
    objects: list[SceneObject]
    pedestrians: list[Pedestrian]
    static: Primitives
    instance_classes: dict[int, str] = field(default_factory=dict)
    instance_categories: dict[int, str] = field(default_factory=dict)
    floor_colours: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    instance_colours: dict[int, str] = field(default_factory=dict)  # furniture instance id -> its colour name
    _walls_at: dict[float, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False, compare=False)

    def wall_footprints(self, height: float) -> tuple[np.ndarray, np.ndarray]:
        """The xy footprints (K, 2) min and max of the wall boxes that span ``height``, remembered per height."""
        if height not in self._walls_at:
            s = self.static
            walls = np.array([self.instance_classes[int(i)] == "wall" for i in s.box_instance], dtype=bool)
            walls &= (s.box_min[:, 2] <= height) & (s.box_max[:, 2] >= height)
            self._walls_at[height] = (s.box_min[walls, :2], s.box_max[walls, :2])
        return self._walls_at[height]

    @property
    def furniture_by_instance(self) -> dict[int, SceneObject]:
        """Render instance id -> the furniture piece it belongs to."""
        return {furniture_instance(self.layout, obj): obj for obj in self.objects}

    @property
    def rooms(self) -> list[Room]:
        return self.layout.rooms

    def room_at(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) world xy -> (N,) room index, −1 outside every room interior."""
        xy = np.atleast_2d(xy)
        out = np.full(len(xy), -1)
        for room in self.rooms:
            inside = (xy[:, 0] >= room.x0) & (xy[:, 0] < room.x1) & (xy[:, 1] >= room.y0) & (xy[:, 1] < room.y1)
            out[inside] = room.index
        return out

    def static_clearance(self, xy: np.ndarray, horizon: float = np.inf) -> np.ndarray:
        """(N, 2) world xy -> (N,) distance to the nearest static footprint (walls, furniture); ≤ 0 inside one.
        Points outside the house get −1. Footprints further than ``horizon`` from every point are not measured: a
        distance beyond ``horizon`` may then come out larger than it is (still beyond it), a nearer one is exact."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        s = self.static
        low, high = xy.min(axis=0), xy.max(axis=0)  # the points' bounding box
        gap = np.maximum(np.maximum(s.box_min[:, :2] - high, low - s.box_max[:, :2]), 0.0)
        near_boxes = np.linalg.norm(gap, axis=1) <= horizon
        lo, hi = s.box_min[None, near_boxes, :2], s.box_max[None, near_boxes, :2]
        box_distance = _box_distance(xy[:, None], lo, hi)  # (N, B)
        distance = box_distance.min(axis=1) if box_distance.shape[1] else np.full(len(xy), np.inf)
        gap = np.maximum(np.maximum(s.cyl_center - high, low - s.cyl_center), 0.0)
        near_cylinders = np.linalg.norm(gap, axis=1) - s.cyl_radius <= horizon
        if near_cylinders.any():
            centre, radius = s.cyl_center[near_cylinders], s.cyl_radius[near_cylinders]
            cyl = _cylinder_distance(xy[:, None], centre[None], radius[None])  # (N, C)
            distance = np.minimum(distance, cyl.min(axis=1))
        return np.where(self._in_house(xy), distance, -1.0)

    def is_free(self, xy: np.ndarray, radius: float = AGENT_RADIUS) -> np.ndarray:
        """(N, 2) -> (N,) bool: an agent of ``radius`` can stand there (static structure only) — inside the house
        and ``static_clearance(xy) > radius`` — with each footprint measured only at the points inside its bounding
        box grown by ``radius`` (the others are further from it than that)."""
        if not radius >= 0:
            raise ValueError(f"an agent's radius is a distance ≥ 0, got {radius}")
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        s = self.static
        reach = radius + 1e-6  # a margin over rounding: a point outside every grown box is free by more than it
        free = self._in_house(xy)
        lo, hi = s.box_min[:, :2], s.box_max[:, :2]
        x, y = xy[:, 0, None], xy[:, 1, None]  # (N, 1): the footprints' (N, B) planes per axis
        near = (x > lo[:, 0] - reach) & (x < hi[:, 0] + reach) & (y > lo[:, 1] - reach) & (y < hi[:, 1] + reach)
        point, box = np.nonzero(near)
        free[point[_box_distance(xy[point], lo[box], hi[box]) <= radius]] = False
        half = s.cyl_radius + reach
        near = (np.abs(x - s.cyl_center[:, 0]) < half) & (np.abs(y - s.cyl_center[:, 1]) < half)
        point, cylinder = np.nonzero(near)
        distance = _cylinder_distance(xy[point], s.cyl_center[cylinder], s.cyl_radius[cylinder])
        free[point[distance <= radius]] = False
        return free

    def _in_house(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) -> (N,) bool: strictly inside the house's outline."""
        return (xy[:, 0] > 0) & (xy[:, 0] < self.layout.width) & (xy[:, 1] > 0) & (xy[:, 1] < self.layout.depth)

    def pedestrian_primitives(self, timestep: int) -> tuple[np.ndarray, ...]:
        """Cylinders of every pedestrian at ``timestep``: centre (2P, 2), radius, z range, colour, instance."""
        centres, radii, z, colours, instances = [], [], [], [], []
        for person in self.pedestrians:
            position = person.positions[min(timestep, len(person.positions) - 1)]
            split = person.height * 0.48
            for (z0, z1), colour, shrink in (
                ((0.0, split), person.legs, 0.75),
                ((split, person.height), person.torso, 1.0),
            ):
                centres.append(position)
                radii.append(person.radius * shrink)
                z.append((z0, z1))
                colours.append(colour)
                instances.append(self._pedestrian_instance(person.index))
        return (
            np.array(centres).reshape(-1, 2),
            np.array(radii),
            np.array(z).reshape(-1, 2),
            np.array(colours).reshape(-1, 3),
            np.array(instances, dtype=np.int64),
        )

    def pedestrian_positions(self, timestep: int) -> np.ndarray:
        """(P, 2) floor positions of the pedestrians at ``timestep``."""
        return np.array([p.positions[min(timestep, len(p.positions) - 1)] for p in self.pedestrians]).reshape(-1, 2)

    def _pedestrian_instance(self, index: int) -> int:
        return 1_000_000 + index

    def world_grid(self, cell_m: float, radius: float = AGENT_RADIUS) -> np.ndarray:
        """(Nx, Ny) bool: where an agent of ``radius`` can stand; cell (a, b) is centred at ((a + ½), (b + ½))·cell."""
        nx, ny = int(np.ceil(self.layout.width / cell_m)), int(np.ceil(self.layout.depth / cell_m))
        a, b = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        centres = np.stack([(a + 0.5) * cell_m, (b + 0.5) * cell_m], axis=-1).reshape(-1, 2)
        return self.is_free(centres, radius).reshape(nx, ny)


def _box_distance(xy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance from points to axis-aligned footprints, over the last axis (x, y): ≤ 0 inside.
    xy, lo, hi broadcast to (..., 2) -> (...)."""
    beyond = np.maximum(lo - xy, xy - hi)  # per axis, < 0 inside the box's span
    return np.linalg.norm(np.maximum(beyond, 0.0), axis=-1) + np.minimum(beyond.max(axis=-1), 0.0)


def _cylinder_distance(xy: np.ndarray, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed distance from points to circular footprints: xy, centre (..., 2), radius (...) broadcast -> (...)."""
    return np.linalg.norm(xy - centre, axis=-1) - radius


def _place_furniture(layout: Layout, rng: np.random.Generator) -> list[SceneObject]:
    objects: list[SceneObject] = []
    for room in layout.rooms:
        if room.kind == "hallway":
            candidates = [c for c in CATEGORIES if c.name in ("plant", "cabinet", "shelf", "lamp")]
            count = int(rng.integers(0, 3))
        else:
            candidates = [c for c in CATEGORIES if room.kind in c.rooms]
            count = int(rng.integers(3, 7))
        for _ in range(count):
            category = candidates[int(rng.integers(len(candidates)))]
            for _attempt in range(25):
                placed = _try_place(category, room, layout, objects, rng)
                if placed is not None:
                    objects.append(placed)
                    break
    return objects


def _try_place(
    category: Category, room: Room, layout: Layout, objects: list[SceneObject], rng: np.random.Generator
) -> SceneObject | None:
    width, depth = rng.uniform(*category.width), rng.uniform(*category.depth)
    height = rng.uniform(*category.height)
    if category.shape == "cylinder":
        depth = width
    margin = 0.08
    if category.against_wall:
        side = int(rng.integers(4))  # 0: wall at y0, 1: at y1, 2: at x0, 3: at x1
        along_x = side < 2
        w, d = (width, depth) if along_x else (depth, width)
        if w + 2 * margin > room.width or d + 2 * margin > room.depth:
            return None
        if along_x:
            x = rng.uniform(room.x0 + margin, room.x1 - margin - w)
            y = room.y0 + margin if side == 0 else room.y1 - margin - d
        else:
            y = rng.uniform(room.y0 + margin, room.y1 - margin - d)
            x = room.x0 + margin if side == 2 else room.x1 - margin - w
    else:
        w, d = (width, depth) if rng.random() < 0.5 else (depth, width)
        x = rng.uniform(room.x0 + 0.7, room.x1 - 0.7 - w) if room.width > w + 1.4 else None
        y = rng.uniform(room.y0 + 0.7, room.y1 - 0.7 - d) if room.depth > d + 1.4 else None
        if x is None or y is None:
            return None
    x0, y0, x1, y1 = x, y, x + w, y + d
    if x0 < room.x0 or y0 < room.y0 or x1 > room.x1 or y1 > room.y1:
        return None
    for other in objects:
        if (
            x0 - FURNITURE_CLEARANCE < other.x1
            and other.x0 < x1 + FURNITURE_CLEARANCE
            and y0 - FURNITURE_CLEARANCE < other.y1
            and other.y0 < y1 + FURNITURE_CLEARANCE
        ):
            return None
    for door in layout.doors:
        nearest = np.clip([door.x, door.y], [x0, y0], [x1, y1])
        if np.hypot(nearest[0] - door.x, nearest[1] - door.y) < DOOR_KEEP_OUT:
            return None
    colour = str(rng.choice(list(COLOURS)))
    return SceneObject(len(objects), category.name, colour, x0, y0, x1, y1, height, room.index)


def _furniture_boxes(obj: SceneObject, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """The boxes of one piece: backed pieces are a seat plus a back strip on one side."""
    category = CATEGORY_BY_NAME[obj.category]
    full = (np.array([obj.x0, obj.y0, 0.0]), np.array([obj.x1, obj.y1, obj.height]))
    if category.shape != "backed":
        return [full]
    seat = (np.array([obj.x0, obj.y0, 0.0]), np.array([obj.x1, obj.y1, category.seat_height]))
    thickness = 0.15 if obj.category != "chair" else 0.08
    side = int(rng.integers(4))
    lo, hi = full[0].copy(), full[1].copy()
    if side == 0:
        hi[1] = lo[1] + thickness
    elif side == 1:
        lo[1] = hi[1] - thickness
    elif side == 2:
        hi[0] = lo[0] + thickness
    else:
        lo[0] = hi[0] - thickness
    return [seat, (lo, hi)]


def _static_primitives(
    layout: Layout,
    objects: list[SceneObject],
    rng: np.random.Generator,
    instance_classes: dict[int, str],
    instance_categories: dict[int, str],
    instance_colours: dict[int, str],
) -> Primitives:
    box_min, box_max, box_colour, box_pattern, box_instance = [], [], [], [], []
    cyl_center, cyl_radius, cyl_z, cyl_colour, cyl_pattern, cyl_instance = [], [], [], [], [], []
    wall_colour = np.array(rng.uniform(0.72, 0.9, 3))
    for index, wall in enumerate(layout.walls):
        lo, hi = wall.box()
        box_min.append(lo)
        box_max.append(hi)
        box_colour.append(wall_colour)
        box_pattern.append(0)
        instance_classes[index] = "wall"
        box_instance.append(index)
    for obj in objects:
        instance = furniture_instance(layout, obj)
        instance_classes[instance] = "furniture"
        instance_categories[instance] = obj.category
        instance_colours[instance] = obj.colour
        colour = np.array(COLOURS[obj.colour])
        pattern = 1 + obj.index % 3
        if CATEGORY_BY_NAME[obj.category].shape == "cylinder":
            cyl_center.append(obj.center)
            cyl_radius.append(float(obj.half_size.min()))
            cyl_z.append((0.0, obj.height))
            cyl_colour.append(colour)
            cyl_pattern.append(pattern)
            cyl_instance.append(instance)
            continue
        for lo, hi in _furniture_boxes(obj, rng):
            box_min.append(lo)
            box_max.append(hi)
            box_colour.append(colour)
            box_pattern.append(pattern)
            box_instance.append(instance)
    return Primitives(
        np.array(box_min, dtype=np.float64),
        np.array(box_max, dtype=np.float64),
        np.array(box_colour),
        np.array(box_pattern, dtype=np.int64),
        np.array(box_instance, dtype=np.int64),
        np.array(cyl_center, dtype=np.float64).reshape(-1, 2),
        np.array(cyl_radius, dtype=np.float64),
        np.array(cyl_z, dtype=np.float64).reshape(-1, 2),
        np.array(cyl_colour).reshape(-1, 3),
        np.array(cyl_pattern, dtype=np.int64),
        np.array(cyl_instance, dtype=np.int64),
    )


def generate_scene(seed: int, num_pedestrians: tuple[int, int] = (1, 4), timesteps: int = 8) -> Scene:
    """A furnished house with moving pedestrians, deterministic from ``seed``."""
    rng = np.random.default_rng(seed)
    layout = generate_layout(rng)
    objects = _place_furniture(layout, rng)
    instance_classes: dict[int, str] = {}
    instance_categories: dict[int, str] = {}
    instance_colours: dict[int, str] = {}
    static = _static_primitives(layout, objects, rng, instance_classes, instance_categories, instance_colours)
    floor_colours = rng.uniform(0.35, 0.75, (len(layout.rooms), 3)) * np.array([1.0, 0.85, 0.7])
    scene = Scene(
        seed, layout, objects, [], static, instance_classes, instance_categories, floor_colours, instance_colours
    )
    count = int(rng.integers(num_pedestrians[0], num_pedestrians[1] + 1))
    scene.pedestrians = simulate_pedestrians(scene, count, timesteps, rng)
    for person in scene.pedestrians:
        scene.instance_classes[scene._pedestrian_instance(person.index)] = "pedestrian"
    return scene


__all__ = ["AGENT_RADIUS", "WALL_HEIGHT", "Primitives", "Scene", "SceneObject", "generate_scene"]

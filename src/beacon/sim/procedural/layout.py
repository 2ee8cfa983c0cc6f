"""House layouts: a rectangular footprint split recursively into 2–6 rooms, with doorways in every split wall.

Splits follow the longer side of the largest room. Narrow splits make hallways. Every split wall gets one
doorway, so the rooms form a connected tree; a later wall never ends inside an earlier doorway.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beacon.sim.procedural.catalogue import ROOM_TYPES

WALL_THICKNESS = 0.12
WALL_HEIGHT = 2.6
DOOR_WIDTH = (0.9, 1.2)
MIN_ROOM_SIDE = 2.4
HALLWAY_WIDTH = (1.3, 1.6)


@dataclass
class Room:
    """An axis-aligned room interior (walls are centred on its borders)."""

    index: int
    x0: float
    y0: float
    x1: float
    y1: float
    kind: str = "living room"

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def depth(self) -> float:
        return self.y1 - self.y0

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return self.x0 + margin <= x <= self.x1 - margin and self.y0 + margin <= y <= self.y1 - margin


@dataclass
class Door:
    """A doorway in a wall: centre (x, y), the wall's axis ("x": the wall runs along x), width, the two rooms."""

    x: float
    y: float
    axis: str
    width: float
    rooms: tuple[int, int]


@dataclass
class Wall:
    """A straight wall segment along ``axis`` at fixed coordinate ``at`` from ``start`` to ``end``."""

    axis: str
    at: float
    start: float
    end: float

    def box(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        half = WALL_THICKNESS / 2
        if self.axis == "x":
            return (self.start, self.at - half, 0.0), (self.end, self.at + half, WALL_HEIGHT)
        return (self.at - half, self.start, 0.0), (self.at + half, self.end, WALL_HEIGHT)


@dataclass
class Layout:
    width: float
    depth: float
    rooms: list[Room]
    doors: list[Door]
    walls: list[Wall]


def _door_clear(doors: list[Door], axis: str, at: float, lo: float, hi: float) -> bool:
    """Whether a new wall along the other axis at coordinate ``at`` between lo..hi avoids existing doorways."""
    for door in doors:
        # A new wall perpendicular to a door's wall meets that wall at (at) along the door's axis.
        if door.axis != axis:
            continue
        along = door.x if axis == "x" else door.y
        across = door.y if axis == "x" else door.x
        if lo - 1e-6 <= across <= hi + 1e-6 and abs(along - at) < door.width / 2 + 0.35:
            return False
    return True


def generate_layout(rng: np.random.Generator) -> Layout:
    """A random house of 2–6 rooms."""
    width, depth = rng.uniform(7.0, 13.0), rng.uniform(6.0, 11.0)
    target_rooms = int(rng.integers(2, 7))
    rooms = [Room(0, 0.0, 0.0, width, depth)]
    doors: list[Door] = []
    walls: list[Wall] = []
    made_hallway = False
    for _ in range(40):
        if len(rooms) >= target_rooms:
            break
        room = max(rooms, key=lambda r: r.width * r.depth)
        split_x = room.width >= room.depth  # cut across the longer side: a wall along y at some x
        side = room.width if split_x else room.depth
        if side < 2 * MIN_ROOM_SIDE:
            break
        hallway = not made_hallway and side > 2 * MIN_ROOM_SIDE + 1.5 and rng.random() < 0.35
        if hallway:
            offset = rng.uniform(*HALLWAY_WIDTH)
            offset = offset if rng.random() < 0.5 else side - offset
        else:
            offset = rng.uniform(MIN_ROOM_SIDE, side - MIN_ROOM_SIDE)
        at = (room.x0 if split_x else room.y0) + offset
        lo, hi = (room.y0, room.y1) if split_x else (room.x0, room.x1)
        if not _door_clear(doors, "x" if split_x else "y", at, lo, hi):
            continue
        made_hallway |= hallway
        new_index = len(rooms)
        if split_x:
            rooms.append(Room(new_index, at, room.y0, room.x1, room.y1))
            room.x1 = at
        else:
            rooms.append(Room(new_index, room.x0, at, room.x1, room.y1))
            room.y1 = at
        door_width = rng.uniform(*DOOR_WIDTH)
        door_at = rng.uniform(lo + 0.3 + door_width / 2, hi - 0.3 - door_width / 2)
        wall_axis = "y" if split_x else "x"  # the wall runs along y when it splits x
        if split_x:
            doors.append(Door(at, door_at, wall_axis, door_width, (room.index, new_index)))
        else:
            doors.append(Door(door_at, at, wall_axis, door_width, (room.index, new_index)))
        walls.append(Wall(wall_axis, at, lo, door_at - door_width / 2))
        walls.append(Wall(wall_axis, at, door_at + door_width / 2, hi))
    walls += [
        Wall("x", 0.0, 0.0, width),
        Wall("x", depth, 0.0, width),
        Wall("y", 0.0, 0.0, depth),
        Wall("y", width, 0.0, depth),
    ]
    _assign_kinds(rooms, rng)
    return Layout(width, depth, rooms, doors, walls)


def _assign_kinds(rooms: list[Room], rng: np.random.Generator) -> None:
    for room in rooms:
        if min(room.width, room.depth) < HALLWAY_WIDTH[1] + 0.05:
            room.kind = "hallway"
        else:
            room.kind = str(rng.choice(ROOM_TYPES))

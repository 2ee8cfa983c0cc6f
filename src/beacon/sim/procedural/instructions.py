"""Instructions and their targets, computed from the scene's geometry and semantics.

Three families, each with several relations and surface templates:
- ``landmark``: behind / in front of / left of / right of / next to / between / past an object ("the red sofa");
  referring expressions are unique among the objects in the local area (colour + category, or the category
  alone when that is unique). Every landmark instruction carries a counterfactual: the same relation about
  another object of the same observation, with its own target; a corrupted copy whose referring words name a
  colour and category found nowhere in the scene; and the targets the same relation gives for every referable
  object of the local area (what guessing an object at random would score).
- ``ego``: turn left / right / around, or go straight, and move N metres.
- ``layout``: through the door on your left/right/ahead/behind, into the room ahead/on your left/..., down the
  hallway, to the nearest / far corner of this room.

Left and right are from the agent's point of view. A target is kept only when a free, reachable floor point lies
within ``SNAP_M`` of where the relation puts it.
"""

from __future__ import annotations

import zlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS
from beacon.sim.procedural.scene import Scene, SceneObject

SNAP_M = 0.45
#: The turn of each ego relation (radians, counter-clockwise from the agent's heading) and the distances it moves.
EGO_TURNS: dict[str, float] = {"straight": 0.0, "turn left": np.pi / 2, "turn right": -np.pi / 2, "turn around": np.pi}
EGO_DISTANCES_M: tuple[float, ...] = (2.0, 2.5, 3.0, 3.5)

TEMPLATES: dict[str, tuple[str, ...]] = {
    "behind": (
        "go behind the {ref}",
        "walk around to the back of the {ref}",
        "stand behind the {ref}",
        "move to the far side of the {ref}",
    ),
    "in front of": (
        "go to the front of the {ref}",
        "stop in front of the {ref}",
        "walk up to the {ref}",
        "stand on this side of the {ref}",
    ),
    "left of": ("go to the left of the {ref}", "stand to the left of the {ref}", "walk to the left side of the {ref}"),
    "right of": (
        "go to the right of the {ref}",
        "stand to the right of the {ref}",
        "walk to the right side of the {ref}",
    ),
    "next to": ("go next to the {ref}", "wait beside the {ref}", "stop by the {ref}"),
    "between": (
        "go between the {ref} and the {ref2}",
        "stand between the {ref} and the {ref2}",
        "walk to the space between the {ref} and the {ref2}",
    ),
    "past": ("walk past the {ref} and stop", "go past the {ref} and wait there", "continue past the {ref} and stop"),
    "turn left": ("turn left and move forward {d}", "turn to your left and walk {d}", "go {d} to your left"),
    "turn right": ("turn right and move forward {d}", "turn to your right and walk {d}", "go {d} to your right"),
    "turn around": ("turn around and move forward {d}", "turn back and walk {d}", "go {d} behind you"),
    "straight": ("go straight {d}", "move forward {d}", "walk straight ahead for {d}"),
    "through door": ("go through the door {side}", "walk through the doorway {side}", "exit through the door {side}"),
    "into room": ("go into the room {side}", "enter the room {side}", "walk into the room {side}"),
    "down hallway": ("go down the hallway", "walk to the end of the hallway", "follow the hallway to its end"),
    "nearest corner": ("go to the nearest corner", "walk to the closest corner of the room"),
    "far corner": ("go to the far corner of the room", "walk to the opposite corner of the room"),
}

FAMILY = {
    **{r: "landmark" for r in ("behind", "in front of", "left of", "right of", "next to", "between", "past")},
    **{r: "ego" for r in ("turn left", "turn right", "turn around", "straight")},
    **{r: "layout" for r in ("through door", "into room", "down hallway", "nearest corner", "far corner")},
}
SIDES = {"ahead": "ahead of you", "left": "on your left", "behind": "behind you", "right": "on your right"}


@dataclass
class Candidate:
    """One instruction with its world-frame target and generator facts."""

    instruction: str
    target_xy: np.ndarray
    relation: str
    template_id: str
    referred: list[int]
    counterfactual: dict | None = None
    corrupted: dict | None = None

    @property
    def family(self) -> str:
        return FAMILY[self.relation]


class InstructionGenerator:
    """Candidates for one start pose. ``free_reachable(xy) -> bool`` and ``snap(xy) -> xy | None`` come from the
    simulator (static structure, reachability from the start within the local area)."""

    def __init__(
        self,
        scene: Scene,
        position: np.ndarray,
        yaw: float,
        local_objects: list[SceneObject],
        snap: Callable[[np.ndarray], np.ndarray | None],
        rng: np.random.Generator,
    ) -> None:
        self.scene, self.position, self.yaw, self.rng, self.snap = scene, position, yaw, rng, snap
        self.objects = local_objects
        # How many local objects share each category and each colour + category (what makes a reference unique).
        self._per_category = Counter(o.category for o in local_objects)
        self._per_name = Counter(o.name for o in local_objects)
        self._absent: list[str] | None = None
        self._targets: dict[tuple[str, int, int | None], np.ndarray | None] = {}  # landmark_target's answers
        self.forward = np.array([np.cos(yaw), np.sin(yaw)])
        self.left = np.array([-np.sin(yaw), np.cos(yaw)])

    # ---- helpers -------------------------------------------------------------------------------------------
    def _template(self, relation: str, **words) -> tuple[str, str]:
        options = TEMPLATES[relation]
        k = int(self.rng.integers(len(options)))
        return options[k].format(**words), f"{relation}/{k}"

    def _side_of(self, xy: np.ndarray) -> str:
        d = xy - self.position
        angle = np.degrees(np.arctan2(d @ self.left, d @ self.forward))
        if -45 <= angle < 45:
            return "ahead"
        if 45 <= angle < 135:
            return "left"
        if -135 <= angle < -45:
            return "right"
        return "behind"

    def referring_expression(self, obj: SceneObject) -> str | None:
        """ "colour category" or "category", whichever is unique among local objects (None if neither is)."""
        if self._per_category[obj.category] == 1 and self.rng.random() < 0.3:
            return obj.category
        return obj.name if self._per_name[obj.name] == 1 else None

    def referable(self, obj: SceneObject) -> bool:
        """Whether some referring expression (category alone, or colour + category) is unique for ``obj``."""
        return self._per_category[obj.category] == 1 or self._per_name[obj.name] == 1

    def absent_reference(self, seed_text: str) -> str:
        """A "colour category" naming nothing in the whole scene (the category itself absent when one is),
        chosen deterministically from ``seed_text`` without touching the generator's random stream."""
        if self._absent is None:
            names = {o.name for o in self.scene.objects}
            present = {o.category for o in self.scene.objects}
            categories = [c.name for c in CATEGORIES if c.name not in present] or [c.name for c in CATEGORIES]
            self._absent = [f"{colour} {c}" for c in categories for colour in COLOURS if f"{colour} {c}" not in names]
        return self._absent[zlib.crc32(seed_text.encode()) % len(self._absent)]

    def relation_targets(self, relation: str) -> list[list[float]]:
        """World-frame targets of ``relation`` about every referable local object (every referable pair for
        "between"): the choices of a guesser that reads the relation but picks the object at random."""
        referable = [o for o in self.objects if self.referable(o)]
        groups = combinations(referable, 2) if relation == "between" else ((o, None) for o in referable)
        targets = [self.landmark_target(relation, obj, other) for obj, other in groups]
        return [t.tolist() for t in targets if t is not None]

    @staticmethod
    def _support(obj: SceneObject, direction: np.ndarray) -> float:
        """Half-extent of the object's footprint along a unit direction."""
        return float(abs(direction[0]) * obj.half_size[0] + abs(direction[1]) * obj.half_size[1])

    # ---- landmark ------------------------------------------------------------------------------------------
    def landmark_target(self, relation: str, obj: SceneObject, other: SceneObject | None = None) -> np.ndarray | None:
        """The snapped target of ``relation`` to ``obj`` (and ``other`` for "between"), or None; remembered, as the
        candidates of one start ask about the same objects again and again."""
        key = (relation, obj.index, None if other is None else other.index)
        if key not in self._targets:
            self._targets[key] = self._landmark_target(relation, obj, other)
        return self._targets[key]

    def _landmark_target(self, relation: str, obj: SceneObject, other: SceneObject | None) -> np.ndarray | None:
        to_object = obj.center - self.position
        distance = float(np.linalg.norm(to_object))
        if distance < 0.5:
            return None
        u = to_object / distance
        n = np.array([-u[1], u[0]])  # the agent's left, seen towards the object
        gap = 0.55
        if relation == "behind":
            point = obj.center + u * (self._support(obj, u) + gap)
        elif relation == "in front of":
            point = obj.center - u * (self._support(obj, u) + gap)
        elif relation == "left of":
            point = obj.center + n * (self._support(obj, n) + gap)
        elif relation == "right of":
            point = obj.center - n * (self._support(obj, n) + gap)
        elif relation == "past":
            point = obj.center + u * (self._support(obj, u) + 1.0)
        elif relation == "next to":
            sides = [np.array(a) for a in ((1, 0), (-1, 0), (0, 1), (0, -1))]
            options = [obj.center + a * (self._support(obj, a) + gap) for a in sides]
            point = min(options, key=lambda p: np.linalg.norm(p - self.position))
        elif relation == "between" and other is not None:
            separation = np.linalg.norm(other.center - obj.center)
            if not 1.4 <= separation <= 5.0:
                return None
            point = (obj.center + other.center) / 2
        else:
            return None
        return self.snap(point)

    def landmark(self, relation: str) -> Candidate | None:
        order = self.rng.permutation(len(self.objects))
        picks = []
        for k in order:
            obj = self.objects[int(k)]
            ref = self.referring_expression(obj)
            if ref is None:
                continue
            other, ref2 = None, None
            if relation == "between":
                partners = [o for o in self.objects if o.index != obj.index and self.referring_expression(o)]
                if not partners:
                    continue
                other = partners[int(self.rng.integers(len(partners)))]
                ref2 = self.referring_expression(other)
            target = self.landmark_target(relation, obj, other)
            if target is None:
                continue
            text, template = self._template(relation, ref=ref, ref2=ref2)
            referred = [obj.index] + ([other.index] if other is not None else [])
            candidate = Candidate(text, target, relation, template, referred)
            # Every referring expression replaced (both of "between"), so the sentence names nothing in the scene.
            absent = [self.absent_reference(f"{text}/{k}") for k in range(len(referred))]
            options = TEMPLATES[relation][int(template.rsplit("/", 1)[1])]
            words = options.format(ref=absent[0], ref2=absent[-1])
            candidate.corrupted = {"instruction": words, "reference": " and ".join(absent)}
            picks.append(candidate)
            if len(picks) == 2:
                break
        if len(picks) < 2:
            return None  # a landmark sample always comes with a counterfactual about another object
        original, swap = picks
        if np.linalg.norm(original.target_xy - swap.target_xy) < 1.0:
            return None
        original.counterfactual = {
            "instruction": swap.instruction,
            "target_xy": swap.target_xy.tolist(),
            "referred": swap.referred,
            "template_id": swap.template_id,
        }
        return original

    # ---- ego-centric directions ----------------------------------------------------------------------------
    def ego(self, relation: str) -> Candidate | None:
        distance = float(self.rng.choice(EGO_DISTANCES_M))
        heading = self.yaw + EGO_TURNS[relation]
        point = self.position + distance * np.array([np.cos(heading), np.sin(heading)])
        target = self.snap(point)
        if target is None:
            return None
        words = f"{distance:g} meters"
        text, template = self._template(relation, d=words)
        return Candidate(text, target, relation, template, [])

    # ---- scene layout --------------------------------------------------------------------------------------
    def _unique_by_side(self, points: list[np.ndarray]) -> dict[str, np.ndarray]:
        by_side: dict[str, list[np.ndarray]] = {}
        for point in points:
            by_side.setdefault(self._side_of(point), []).append(point)
        return {side: items[0] for side, items in by_side.items() if len(items) == 1}

    def layout(self, relation: str) -> Candidate | None:
        scene = self.scene
        current = int(scene.room_at(self.position[None])[0])
        if relation == "through door":
            doors = [d for d in scene.layout.doors if current in d.rooms]
            unique = self._unique_by_side([np.array([d.x, d.y]) for d in doors])
            if not unique:
                return None
            side = list(unique)[int(self.rng.integers(len(unique)))]
            door_xy = unique[side]
            away = door_xy - self.position
            door = next(d for d in doors if np.allclose([d.x, d.y], door_xy))
            normal = np.array([1.0, 0.0]) if door.axis == "y" else np.array([0.0, 1.0])
            normal = normal if normal @ away >= 0 else -normal
            target = self.snap(door_xy + normal * 1.0)
            words = {"side": SIDES[side]}
        elif relation == "into room":
            neighbours = {r for d in scene.layout.doors if current in d.rooms for r in d.rooms} - {current}
            centres = [np.array(scene.rooms[r].center) for r in sorted(neighbours) if scene.rooms[r].kind != "hallway"]
            unique = self._unique_by_side(centres)
            if not unique:
                return None
            side = list(unique)[int(self.rng.integers(len(unique)))]
            target = self.snap(unique[side])
            words = {"side": SIDES[side]}
        elif relation == "down hallway":
            if current < 0 or scene.rooms[current].kind != "hallway":
                return None
            room = scene.rooms[current]
            along_x = room.width >= room.depth
            axis = np.array([1.0, 0.0]) if along_x else np.array([0.0, 1.0])
            axis = axis if axis @ self.forward >= 0 else -axis
            lo, hi = (room.x0, room.x1) if along_x else (room.y0, room.y1)
            end = (hi - 0.8) if axis.sum() > 0 else (lo + 0.8)
            point = np.array([end, room.center[1]]) if along_x else np.array([room.center[0], end])
            if np.linalg.norm(point - self.position) < 2.0:
                return None
            target, words = self.snap(point), {}
        elif relation in ("nearest corner", "far corner"):
            if current < 0:
                return None
            room = scene.rooms[current]
            inset = 0.55
            corners = [
                np.array([x, y]) for x in (room.x0 + inset, room.x1 - inset) for y in (room.y0 + inset, room.y1 - inset)
            ]
            distances = [np.linalg.norm(c - self.position) for c in corners]
            ranked = np.argsort(distances)
            pick = corners[int(ranked[0] if relation == "nearest corner" else ranked[-1])]
            if relation == "nearest corner" and distances[int(ranked[0])] > 0.8 * distances[int(ranked[1])]:
                return None  # no clearly nearest corner
            target, words = self.snap(pick), {}
        else:
            return None
        if target is None:
            return None
        text, template = self._template(relation, **words)
        return Candidate(text, target, relation, template, [])

    def candidate(self, relation: str) -> Candidate | None:
        family = FAMILY[relation]
        if family == "landmark":
            return self.landmark(relation)
        if family == "ego":
            return self.ego(relation)
        return self.layout(relation)


def template_count() -> int:
    """Number of distinct surface templates over all relations."""
    return sum(len(options) for options in TEMPLATES.values())

"""What procedural houses are furnished with: furniture categories with realistic sizes, colours, room types."""

from __future__ import annotations

import re
from dataclasses import dataclass

#: Named colours (linear RGB in [0, 1]) used for furniture; names appear in instructions.
COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.80, 0.12, 0.10),
    "orange": (0.92, 0.50, 0.10),
    "yellow": (0.92, 0.85, 0.15),
    "green": (0.15, 0.60, 0.20),
    "blue": (0.12, 0.25, 0.80),
    "purple": (0.50, 0.18, 0.65),
    "pink": (0.95, 0.55, 0.70),
    "brown": (0.45, 0.28, 0.12),
    "black": (0.06, 0.06, 0.07),
    "white": (0.93, 0.93, 0.90),
    "gray": (0.50, 0.50, 0.52),
}

#: Clothing colours for pedestrians (never referred to by instructions).
CLOTHING: tuple[tuple[float, float, float], ...] = (
    (0.15, 0.20, 0.45),
    (0.55, 0.10, 0.12),
    (0.20, 0.35, 0.20),
    (0.70, 0.65, 0.55),
    (0.25, 0.25, 0.28),
    (0.85, 0.75, 0.20),
    (0.45, 0.30, 0.55),
    (0.80, 0.80, 0.82),
)

ROOM_TYPES = ("living room", "bedroom", "kitchen", "office", "dining room")


@dataclass(frozen=True)
class Category:
    """A furniture category. Sizes are (min, max) in metres: width along the wall, depth away from it, height.

    ``shape``: "box"; "backed" (a low box with a tall back strip on the wall side: chairs, sofas, beds);
    "cylinder" (plants, lamps; width is the diameter).
    """

    name: str
    width: tuple[float, float]
    depth: tuple[float, float]
    height: tuple[float, float]
    shape: str
    rooms: tuple[str, ...]
    against_wall: bool = True
    seat_height: float = 0.45


CATEGORIES: tuple[Category, ...] = (
    Category("table", (1.2, 1.8), (0.8, 1.0), (0.72, 0.78), "box", ("dining room", "kitchen", "living room"), False),
    Category("chair", (0.45, 0.55), (0.45, 0.55), (0.85, 1.0), "backed", ROOM_TYPES, False),
    Category("sofa", (1.7, 2.3), (0.8, 0.95), (0.8, 0.95), "backed", ("living room",)),
    Category("bed", (1.4, 1.8), (1.9, 2.1), (0.9, 1.1), "backed", ("bedroom",), seat_height=0.55),
    Category("cabinet", (0.8, 1.2), (0.4, 0.5), (0.85, 0.95), "box", ("kitchen", "dining room", "office", "bedroom")),
    Category("shelf", (0.8, 1.2), (0.3, 0.4), (1.7, 2.0), "box", ("living room", "office", "bedroom")),
    Category("counter", (1.6, 2.4), (0.6, 0.65), (0.9, 0.95), "box", ("kitchen",)),
    Category("plant", (0.35, 0.55), (0.35, 0.55), (0.9, 1.6), "cylinder", ROOM_TYPES),
    Category("tv stand", (1.2, 1.6), (0.4, 0.5), (0.45, 0.55), "box", ("living room", "bedroom")),
    Category("wardrobe", (1.0, 1.6), (0.55, 0.65), (1.9, 2.1), "box", ("bedroom",)),
    Category("desk", (1.1, 1.4), (0.6, 0.7), (0.72, 0.76), "box", ("office", "bedroom")),
    Category("armchair", (0.8, 0.9), (0.8, 0.9), (0.85, 0.95), "backed", ("living room", "office")),
    Category("fridge", (0.65, 0.75), (0.65, 0.75), (1.75, 1.9), "box", ("kitchen",)),
    Category("lamp", (0.3, 0.4), (0.3, 0.4), (1.5, 1.7), "cylinder", ("living room", "bedroom", "office")),
)

CATEGORY_BY_NAME: dict[str, Category] = {c.name: c for c in CATEGORIES}


def named_categories(instruction: str) -> list[str]:
    """Every catalogue category an instruction names, in the order it names them ("between the red sofa and the
    lamp" -> ["sofa", "lamp"]), whole words only ("armchair" is not "chair", "stand behind" not "tv stand")."""
    found = sorted((m.start(), c.name) for c in CATEGORIES for m in re.finditer(rf"\b{c.name}\b", instruction))
    return [name for _, name in found]


def first_named_category(instruction: str) -> str | None:
    """The first of :func:`named_categories`, or None when the instruction names none."""
    names = named_categories(instruction)
    return names[0] if names else None


def first_reference(instruction: str) -> tuple[str, str | None]:
    """(category, colour) of the object a landmark instruction names first: :func:`first_named_category` and the
    colour word right before it, None when the phrase names the category alone ("the chair", said only when it is
    the one chair of the local area). Raises ValueError when the instruction names no catalogue category."""
    category = first_named_category(instruction)
    if category is None:
        raise ValueError(f"no catalogue category in {instruction!r}")
    before = instruction[: re.search(rf"\b{category}\b", instruction).start()].split()
    return category, (before[-1] if before and before[-1] in COLOURS else None)

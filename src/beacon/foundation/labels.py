"""Dense labels of a procedural observation: per pixel, what it shows and, for furniture, its colour name.

``category``: 0 floor, 1 wall, 2 ceiling, 3 pedestrian, then the catalogue's furniture categories in catalogue
order; ``colour``: 0 for anything that is not furniture, then the catalogue's colour names. A pixel that sees
nothing (no ray hit) is ``IGNORE`` in both.
"""

from __future__ import annotations

import numpy as np

from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS
from beacon.sim.protocol import Observation

STRUCTURE = ("floor", "wall", "ceiling", "pedestrian")
CATEGORY_LABELS: tuple[str, ...] = (*STRUCTURE, *(c.name for c in CATEGORIES))
COLOUR_LABELS: tuple[str, ...] = ("none", *COLOURS)
IGNORE = -1


def dense_labels(observation: Observation, instance_colours: dict[int, str]) -> tuple[np.ndarray, np.ndarray]:
    """(category, colour), each int8 (V, H, W), of ``observation`` (which carries its instance map, classes and
    furniture categories); ``instance_colours``: furniture instance id -> colour name (the scene's)."""
    if observation.instance is None:
        raise ValueError("the observation has no instance map; dense labels need the procedural simulator's")
    category_of = {name: k for k, name in enumerate(CATEGORY_LABELS)}
    colour_of = {name: k for k, name in enumerate(COLOUR_LABELS)}
    instance = observation.instance
    ids = np.unique(instance)
    category_lut = np.full(len(ids), IGNORE, dtype=np.int8)
    colour_lut = np.full(len(ids), IGNORE, dtype=np.int8)
    for k, i in enumerate(ids.tolist()):
        kind = observation.instance_classes.get(i)
        if kind == "furniture":
            category_lut[k] = category_of[observation.instance_categories[i]]
            colour_lut[k] = colour_of[instance_colours[i]]
        elif kind in category_of:
            category_lut[k], colour_lut[k] = category_of[kind], 0
    where = np.searchsorted(ids, instance)
    return category_lut[where], colour_lut[where]

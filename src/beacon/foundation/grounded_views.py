"""Rendered observations with what each view shows of every piece of furniture: the VLM's pretraining material.

Per observation (the 4-view rig of :mod:`beacon.foundation.render_set`'s poses) the set keeps the views, their
depth, the rig, the instance map, and a table of the furniture it sees — up to ``SLOTS`` pieces, the most visible
first, ``-1`` padding the rest: catalogue category and colour indices, the centre in the agent frame, the pixels
seen in each view and, per view, a point on the piece's mask (the mask pixel nearest its centroid, normalised to
[0, 1] as (u along the width, v down the height)). Questions and answers are made from this table
(:mod:`beacon.foundation.grounded_qa`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beacon.foundation.render_set import SetSpec, load_or_render_arrays, observations
from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS

SLOTS = 16
MIN_PIXELS = 40  # a piece seen by fewer pixels in every view is not in the table
CATEGORY_NAMES: tuple[str, ...] = tuple(c.name for c in CATEGORIES)
COLOUR_NAMES: tuple[str, ...] = tuple(COLOURS)
KIND = "grounded-"


@dataclass
class GroundedViews:
    """N observations of V views: rgb uint8 (N, V, H, W, 3), depth float16 (N, V, H, W) metres, intrinsics
    (N, V, 3, 3), cam_to_agent (N, V, 4, 4), instance int16 (N, V, H, W); the furniture table, SLOTS per
    observation: category, colour, instance (N, S) (−1 empty), xy (N, S, 2) agent frame, pixels (N, S, V),
    point (N, S, V, 2) (u, v)."""

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: np.ndarray
    cam_to_agent: np.ndarray
    instance: np.ndarray
    category: np.ndarray
    colour: np.ndarray
    object_instance: np.ndarray
    xy: np.ndarray
    pixels: np.ndarray
    point: np.ndarray

    def __len__(self) -> int:
        return len(self.rgb)

    def objects(self, index: int) -> list[int]:
        """The filled slots of observation ``index``."""
        return [int(k) for k in np.flatnonzero(self.category[index] >= 0)]


def mask_point(mask: np.ndarray) -> tuple[float, float]:
    """(u, v) in [0, 1] of the pixel of a non-empty (H, W) mask nearest to its centroid (so it lies on the mask)."""
    rows, cols = np.nonzero(mask)
    nearest = np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2)
    height, width = mask.shape
    return (cols[nearest] + 0.5) / width, (rows[nearest] + 0.5) / height


def _render_scene(spec: SetSpec, index: int) -> dict[str, np.ndarray]:
    parts: dict[str, list[np.ndarray]] = {name: [] for name in GroundedViews.__dataclass_fields__}
    for scene, pose, observation in observations(spec, index):
        views = observation.instance.shape[0]
        table = {
            "category": np.full(SLOTS, -1, np.int8),
            "colour": np.full(SLOTS, -1, np.int8),
            "object_instance": np.full(SLOTS, -1, np.int16),
            "xy": np.zeros((SLOTS, 2), np.float32),
            "pixels": np.zeros((SLOTS, views), np.int32),
            "point": np.zeros((SLOTS, views, 2), np.float32),
        }
        seen = []
        for instance, obj in scene.furniture_by_instance.items():
            masks = observation.instance == instance
            pixels = masks.reshape(views, -1).sum(1)
            if pixels.max() >= MIN_PIXELS:
                seen.append((int(pixels.sum()), instance, obj, masks, pixels))
        seen.sort(key=lambda entry: -entry[0])
        for slot, (_, instance, obj, masks, pixels) in enumerate(seen[:SLOTS]):
            table["category"][slot] = CATEGORY_NAMES.index(obj.category)
            table["colour"][slot] = COLOUR_NAMES.index(obj.colour)
            table["object_instance"][slot] = instance
            table["xy"][slot] = pose.world_to_agent(obj.center)
            table["pixels"][slot] = pixels
            for view in np.flatnonzero(pixels):
                table["point"][slot, view] = mask_point(masks[view])
        for name, value in table.items():
            parts[name].append(value)
        parts["rgb"].append(observation.rgb)
        parts["depth"].append(observation.depth.astype(np.float16))
        parts["intrinsics"].append(observation.intrinsics.astype(np.float32))
        parts["cam_to_agent"].append(observation.cam_to_agent.astype(np.float32))
        parts["instance"].append(observation.instance.astype(np.int16))
    return {name: np.stack(values) for name, values in parts.items()}


def load_or_render(spec: SetSpec, cache_dir: str | Path, workers: int = 2) -> GroundedViews:
    """The grounded set of ``spec``, cached under ``cache_dir`` as ``grounded-<split>-<fingerprint>.npz``."""
    return GroundedViews(**load_or_render_arrays(spec, cache_dir, workers, _render_scene, KIND))

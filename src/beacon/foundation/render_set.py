"""Rendered sets for pretraining and probing: random poses in procedural scenes, with their dense labels.

``pretrain`` scenes (ids ``pretrain-0000`` …) are a split of their own, so their houses are never the benchmark's;
the probe's test set renders the benchmark's own val scenes (``val-0000`` …, the data config's simulator seed).
A set is deterministic from its :class:`SetSpec` and cached as one ``.npz`` under ``cache_dir`` named by the
spec's fingerprint; a cached file is reused, never rebuilt in place.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from rich.progress import Progress

from beacon.foundation.labels import dense_labels
from beacon.sim.procedural.renderer import RigSpec
from beacon.sim.procedural.scene import Scene
from beacon.sim.procedural.simulator import ProceduralSimulator, scene_seed
from beacon.sim.protocol import Observation, Pose

#: Bumped when what a spec renders changes, so that old caches are not reused.
RENDER_VERSION = 1


@dataclass(frozen=True)
class SetSpec:
    """``scenes`` scenes of ``split`` of the simulator with ``seed``, ``poses_per_scene`` random free poses in each
    (random yaw and timestep), 4 views of ``image_size``²."""

    split: str
    scenes: int
    poses_per_scene: int
    seed: int = 0
    image_size: int = 112
    first_scene: int = 0

    def fingerprint(self) -> str:
        text = json.dumps({**asdict(self), "version": RENDER_VERSION}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class RenderedSet:
    """rgb uint8 (N, V, H, W, 3); category and colour int8 (N, V, H, W) (:mod:`beacon.foundation.labels`)."""

    rgb: np.ndarray
    category: np.ndarray
    colour: np.ndarray

    def images(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Every view as an image: rgb uint8 (N·V, 3, H, W), category and colour int64 (N·V, H, W)."""
        rgb = torch.from_numpy(self.rgb).flatten(0, 1).permute(0, 3, 1, 2).contiguous()
        return (
            rgb,
            torch.from_numpy(self.category).flatten(0, 1).long(),
            torch.from_numpy(self.colour).flatten(0, 1).long(),
        )


def observations(spec: SetSpec, index: int) -> Iterator[tuple[Scene, Pose, Observation]]:
    """Scene ``index`` of ``spec`` and its ``poses_per_scene`` observations at random free poses (random yaw and
    timestep), deterministic from the spec."""
    scene_id = f"{spec.split}-{index:04d}"
    simulator = ProceduralSimulator(
        seed=spec.seed, scenes={spec.split: index + 1}, rig=RigSpec(size=spec.image_size), cache_scenes=1
    )
    scene = simulator.scene(scene_id)
    rng = np.random.default_rng(scene_seed(spec.seed + 7, scene_id))
    made = 0
    while made < spec.poses_per_scene:
        xy = rng.uniform((0.0, 0.0), (scene.layout.width, scene.layout.depth), size=(64, 2))
        free = xy[scene.is_free(xy)]
        for x, y in free[: spec.poses_per_scene - made]:
            pose = Pose(float(x), float(y), float(rng.uniform(-np.pi, np.pi)))
            made += 1
            yield scene, pose, simulator.render(scene_id, pose, int(rng.integers(simulator.timesteps)))


def _render_scene(spec: SetSpec, index: int) -> dict[str, np.ndarray]:
    rgb, category, colour = [], [], []
    for scene, _, observation in observations(spec, index):
        labels = dense_labels(observation, scene.instance_colours)
        rgb.append(observation.rgb)
        category.append(labels[0])
        colour.append(labels[1])
    return {"rgb": np.stack(rgb), "category": np.stack(category), "colour": np.stack(colour)}


SceneRenderer = Callable[[SetSpec, int], dict[str, np.ndarray]]


def render(spec: SetSpec, workers: int = 2, render_scene: SceneRenderer = _render_scene) -> dict[str, np.ndarray]:
    """Render the set's scenes with ``render_scene`` (``workers`` processes, one scene each at a time), with a
    progress bar: each array of the scenes' parts, concatenated along the first axis."""
    indices = range(spec.first_scene, spec.first_scene + spec.scenes)
    parts = []
    with (
        Progress(transient=True) as progress,
        ProcessPoolExecutor(max(workers, 1), initializer=torch.set_num_threads, initargs=(1,)) as pool,
    ):
        task = progress.add_task(f"rendering {spec.split} ({spec.scenes} scenes)", total=spec.scenes)
        for part in pool.map(render_scene, [spec] * len(indices), indices):
            parts.append(part)
            progress.advance(task)
    return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}


def load_or_render_arrays(
    spec: SetSpec, cache_dir: str | Path, workers: int = 2, render_scene: SceneRenderer = _render_scene, kind: str = ""
) -> dict[str, np.ndarray]:
    """The arrays of the set from ``cache_dir/<kind><split>-<fingerprint>.npz``, rendered by ``render_scene`` and
    written there first when missing (``kind`` tells sets of other renderers apart)."""
    path = Path(cache_dir) / f"{kind}{spec.split}-{spec.fingerprint()}.npz"
    if path.is_file():
        with np.load(path) as stored:
            return {key: stored[key] for key in stored.files}
    arrays = render(spec, workers, render_scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp.npz")
    np.savez(temporary, **arrays)
    temporary.replace(path)
    return arrays


def load_or_render(spec: SetSpec, cache_dir: str | Path, workers: int = 2) -> RenderedSet:
    """The dense-label set of ``spec`` (cached under ``cache_dir``, :func:`load_or_render_arrays`)."""
    return RenderedSet(**load_or_render_arrays(spec, cache_dir, workers))

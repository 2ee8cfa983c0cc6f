"""Pedestrians: person-sized cylinders walking between random goals, avoiding furniture, walls and each other.

Each pedestrian follows the geodesic descent of a distance field towards its goal at its own speed, one step
per timestep (1 s); a step that would bring two pedestrians closer than their radii plus a margin is skipped
(the pedestrian waits). Pedestrians are never part of the static structure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beacon.geometry.geodesic import descend, geodesic_distance
from beacon.sim.procedural.catalogue import CLOTHING

GRID_CELL = 0.1


@dataclass
class Pedestrian:
    """A person-sized cylinder pair moving along waypoints; ``positions[t]`` is its floor xy at timestep t."""

    index: int
    radius: float
    height: float
    legs: tuple[float, float, float]
    torso: tuple[float, float, float]
    positions: np.ndarray


def clothing(rng: np.random.Generator) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Two different clothing colours (legs, torso)."""
    first, second = rng.choice(len(CLOTHING), 2, replace=False)
    return CLOTHING[int(first)], CLOTHING[int(second)]


def simulate_pedestrians(scene, count: int, timesteps: int, rng: np.random.Generator) -> list[Pedestrian]:
    """``count`` pedestrians with positions for ``timesteps`` steps in ``scene`` (a procedural Scene)."""
    radius = 0.24
    free = scene.world_grid(GRID_CELL, radius + 0.04)
    cells = np.argwhere(free)
    if len(cells) == 0 or count == 0:
        return []
    people = []
    current, goals, fields, speeds = [], [], [], []
    for index in range(count):
        start = tuple(cells[int(rng.integers(len(cells)))])
        if any(np.hypot(start[0] - c[0], start[1] - c[1]) * GRID_CELL < 0.8 for c in current):
            continue
        current.append(start)
        goals.append(None)
        fields.append(None)
        speeds.append(float(rng.uniform(0.7, 1.3)))
        legs, torso = clothing(rng)
        people.append(Pedestrian(index, radius, float(rng.uniform(1.6, 1.85)), legs, torso, np.zeros((timesteps, 2))))
    for t in range(timesteps):
        for k, person in enumerate(people):
            if t > 0:
                if goals[k] is None or current[k] == goals[k]:
                    goals[k] = tuple(cells[int(rng.integers(len(cells)))])
                    fields[k] = geodesic_distance(free, np.array(goals[k]), GRID_CELL).numpy()
                    if not np.isfinite(fields[k][current[k]]):
                        goals[k] = None
                        continue
                proposal = descend(fields[k], current[k], max(1, round(speeds[k] / GRID_CELL)))[-1]
                others = [current[o] for o in range(len(people)) if o != k]
                if all(
                    np.hypot(proposal[0] - o[0], proposal[1] - o[1]) * GRID_CELL > 2 * radius + 0.15 for o in others
                ):
                    current[k] = proposal
            person.positions[t] = (np.array(current[k]) + 0.5) * GRID_CELL
    return people

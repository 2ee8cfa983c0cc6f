"""Stage-1 answers: the paper's example, the eight bins and their edges, the range threshold."""

from __future__ import annotations

import math

import pytest

from beacon.data.stage1 import answer, direction_bin


def test_the_papers_example() -> None:
    assert answer((1.0, 1.0)) == "Move towards the FrontLeft region with a small step."


@pytest.mark.parametrize(
    ("degrees", "expected"),
    [
        (0, "Front"),
        (45, "FrontLeft"),
        (90, "Left"),
        (135, "BackLeft"),
        (180, "Back"),
        (-135, "BackRight"),
        (-90, "Right"),
        (-45, "FrontRight"),
    ],
)
def test_bin_centres(degrees: float, expected: str) -> None:
    angle = math.radians(degrees)
    assert direction_bin((math.cos(angle), math.sin(angle))) == expected


def test_bin_edges_are_half_open() -> None:
    # Front covers [−22.5°, 22.5°): −22.5° is Front, +22.5° is already FrontLeft.
    def at(degrees: float) -> str:
        return direction_bin((math.cos(math.radians(degrees)), math.sin(math.radians(degrees))))

    assert at(-22.4999) == "Front" and at(22.4999) == "Front" and at(22.5001) == "FrontLeft"
    assert at(-22.5001) == "FrontRight" and at(67.5001) == "Left" and at(-157.4999) == "BackRight"
    assert direction_bin((-1.0, 0.0)) == "Back" and direction_bin((-1.0, -0.0)) == "Back"


def test_step_size_threshold() -> None:
    assert answer((2.39, 0.0)).endswith("small step.")
    assert answer((2.4, 0.0)).endswith("big step.")
    assert answer((0.0, -3.0), d_range=3.5) == "Move towards the Right region with a small step."

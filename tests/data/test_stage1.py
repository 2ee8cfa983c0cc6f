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


def test_an_answer_in_each_form() -> None:
    from beacon.data.stage1 import FORMS, in_form, parts

    stored = answer((1.0, 1.0))
    assert in_form(stored, "paper") == stored == "Move towards the FrontLeft region with a small step."
    assert in_form(stored, "direction_first") == "FrontLeft region with a small step."
    assert in_form(answer((-5.0, -0.5)), "direction_first") == "Back region with a big step."
    assert set(FORMS) == {"paper", "direction_first"}
    assert parts(answer((-5.0, -0.5))) == ("Back", "big")
    with pytest.raises(ValueError, match="unknown Stage-1 answer form"):
        in_form(stored, "reversed")
    with pytest.raises(ValueError, match="not a Stage-1 answer"):
        in_form("Move towards the Up region with a small step.", "paper")


def test_stage1_trains_on_the_answers_in_its_form() -> None:
    from omegaconf import OmegaConf

    from beacon.lit.stages import Stage1Module
    from tests.smoke_model import smoke_config

    cfg = smoke_config()
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    model = OmegaConf.to_container(cfg.model, resolve=True)
    optim = dict(cfg.optim.stage1)
    batch = {"stage1_answer": [answer((0.0, 3.0)), answer((0.5, -0.1))]}
    assert optim["answer_form"] == "paper"
    assert Stage1Module(model, grid, optim).answers(batch) == batch["stage1_answer"]
    first = Stage1Module(model, grid, {**optim, "answer_form": "direction_first"})
    assert first.answers(batch) == ["Left region with a big step.", "Front region with a small step."]
    with pytest.raises(ValueError, match="answer_form must be one of"):
        Stage1Module(model, grid, {**optim, "answer_form": "backwards"})

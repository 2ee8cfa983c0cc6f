"""The RoboPoint / RoboRefer answer parser: hand-worked answers, and properties (it never raises; what it formats
it reads back)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beacon.baselines.answer_parser import parse_answer


def _flat(points) -> list[float]:
    return [c for point in points for c in point]


@pytest.mark.parametrize(
    "text, points, dropped, boxes",
    [
        ("[(0.25, 0.5), (0.75, 0.125)]", [(0.25, 0.5), (0.75, 0.125)], 0, 0),
        ("Answer: [(0.1,0.2)]", [(0.1, 0.2)], 0, 0),
        ("[[0.3, 0.4]]", [(0.3, 0.4)], 0, 0),
        ("[(0.2, 0.2, 0.4, 0.6)]", [(0.3, 0.4)], 0, 1),  # a box stands for its centre
        ("[(1.5, 0.2), (0.5, 0.5)]", [(0.5, 0.5)], 1, 0),  # outside [0, 1]: dropped and counted
        ("[(120, 340)]", [], 1, 0),  # pixel coordinates are not normalised: dropped
        ("I cannot see a sofa.", [], 0, 0),
        ("[(0.5, )]", [], 0, 0),
        ("", [], 0, 0),
        ("[(.5, 1e-1)]", [(0.5, 0.1)], 0, 0),
    ],
)
def test_hand_worked_answers(text, points, dropped, boxes) -> None:
    parsed = parse_answer(text)
    assert _flat(parsed.points) == pytest.approx(_flat(points)) and len(parsed.points) == len(points)
    assert parsed.dropped == dropped and parsed.boxes == boxes
    assert parsed.ok == bool(points)


def test_non_text_gives_no_points() -> None:
    for value in (None, 3, ["(0.1, 0.2)"], {"answer": "(0.1, 0.2)"}):
        assert not parse_answer(value).ok


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_never_raises_on_any_text(text) -> None:
    parsed = parse_answer(text)
    assert all(0.0 <= u <= 1.0 and 0.0 <= v <= 1.0 for u, v in parsed.points)


unit = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(unit, unit), min_size=1, max_size=8), st.sampled_from(["", "Answer: ", "Sure! "]))
def test_formatted_points_are_read_back(points, prefix) -> None:
    text = prefix + "[" + ", ".join(f"({u:.4f}, {v:.4f})" for u, v in points) + "]"
    parsed = parse_answer(text)
    assert _flat(parsed.points) == pytest.approx(_flat([(round(u, 4), round(v, 4)) for u, v in points]), abs=1e-9)

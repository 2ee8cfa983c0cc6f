"""Stage-1 answers: the auto-derived direction-and-range text the VLM is instruction-tuned on (paper §IV-A).

Direction is one of eight 45° bins of atan2(y, x) in the agent frame (x forward, y left), centred on Front (0°),
FrontLeft (45°), Left (90°), BackLeft (135°), Back (180°), BackRight (−135°), Right (−90°), FrontRight (−45°);
Front covers [−22.5°, 22.5°). The step is "small" when the target is closer than ``d_range`` metres, else "big".
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

DIRECTIONS: tuple[str, ...] = ("Front", "FrontLeft", "Left", "BackLeft", "Back", "BackRight", "Right", "FrontRight")
TEMPLATE = "Move towards the {direction} region with a {step} step."
#: How Stage 1 writes an answer (``optim.stage1.answer_form``): the paper's example template, or the same words
#: with the direction first, so that the position of [NAV] itself predicts it — after the paper's template the
#: token [NAV] predicts is always "Move" (experiments/foundation/README.md, question 35).
FORMS: dict[str, str] = {"paper": TEMPLATE, "direction_first": "{direction} region with a {step} step."}
_STORED = re.compile(r"Move towards the (\w+) region with a (small|big) step\.")


def direction_bin(target_xy: Sequence[float]) -> str:
    """The 45° direction bin of an agent-frame point."""
    angle = math.degrees(math.atan2(float(target_xy[1]), float(target_xy[0])))  # (−180, 180]
    index = math.floor((angle + 22.5) / 45.0) % 8  # bin k covers [45k − 22.5, 45k + 22.5)
    return DIRECTIONS[index]


def answer(target_xy: Sequence[float], d_range: float = 2.4) -> str:
    """The templated Stage-1 answer for an agent-frame target, e.g.
    ``answer((1.0, 1.0)) == "Move towards the FrontLeft region with a small step."``."""
    distance = math.hypot(float(target_xy[0]), float(target_xy[1]))
    return TEMPLATE.format(direction=direction_bin(target_xy), step="small" if distance < d_range else "big")


def parts(stored: str) -> tuple[str, str]:
    """(direction, step) of a stored answer (the paper's template, as the dataset holds it); ValueError for an
    answer that is not in the template."""
    match = _STORED.fullmatch(stored)
    if match is None or match.group(1) not in DIRECTIONS:
        raise ValueError(f"{stored!r} is not a Stage-1 answer in the paper's template")
    return match.group(1), match.group(2)


def in_form(stored: str, form: str) -> str:
    """A stored answer written in ``form`` of :data:`FORMS`, e.g. ``in_form("Move towards the Left region with a big
    step.", "direction_first") == "Left region with a big step."``; ValueError for an unknown form or an answer
    that is not in the template (:func:`parts`)."""
    if form not in FORMS:
        raise ValueError(f"unknown Stage-1 answer form {form!r}; one of {sorted(FORMS)}")
    direction, step = parts(stored)
    return FORMS[form].format(direction=direction, step=step)

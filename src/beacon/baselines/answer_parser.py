"""Parsing RoboPoint / RoboRefer-style answers: ``[(x1, y1), (x2, y2), ...]`` with coordinates normalised to
[0, 1]; a 4-tuple is a box ``(x1, y1, x2, y2)`` and stands for its centre (RoboPoint's evaluation treats 4-tuples
as boxes). Brackets may be round or square. Never raises: text with no usable point parses to no points, which
scores as a miss and is counted by the caller; points outside [0, 1] are dropped and counted.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_TUPLE = re.compile(rf"[\(\[]\s*({_NUMBER})\s*,\s*({_NUMBER})\s*(?:,\s*({_NUMBER})\s*,\s*({_NUMBER})\s*)?[\)\]]")


@dataclass
class ParsedAnswer:
    """``points`` (u, v) in [0, 1] in answer order; ``dropped`` tuples outside [0, 1]; ``boxes`` 4-tuples used."""

    points: list[tuple[float, float]] = field(default_factory=list)
    dropped: int = 0
    boxes: int = 0

    @property
    def ok(self) -> bool:
        return bool(self.points)


def parse_answer(text: object) -> ParsedAnswer:
    """Every (u, v) point of an answer; anything that is not text, or holds no tuple, gives no points."""
    parsed = ParsedAnswer()
    if not isinstance(text, str):
        return parsed
    for match in _TUPLE.finditer(text):
        values = [float(g) for g in match.groups() if g is not None]
        if len(values) == 4:
            parsed.boxes += 1
            values = [(values[0] + values[2]) / 2.0, (values[1] + values[3]) / 2.0]
        u, v = values
        if 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0:
            parsed.points.append((u, v))
        else:
            parsed.dropped += 1
    return parsed

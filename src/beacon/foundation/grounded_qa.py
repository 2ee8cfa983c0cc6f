"""Grounded questions and answers about an observation, for pretraining the tiny VLM (Stage 0).

Made from the furniture table of :mod:`beacon.foundation.grounded_views`: what InternVL's pretraining data teaches
a VLM, about this world — naming objects (their colour, their category, which view shows them, what a view shows),
pointing to a named object in image space, where a named object lies around the agent (a 45° direction bin and the
range to half a metre), counting, which of two objects is nearer, and a caption of every view (what opens a
conversation, as captioning comes first in a VLM's pretraining). Nothing of the navigation targets or the
Stage-1 answers. A name ("the red chair") is only asked about when no other visible piece has it.

Answers are words of the tokenizer: a pointing answer is ``"2 : [ ( 0.41 , 0.62 ) ]"`` (the view index and the
point, RoboPoint's all-views format once :func:`compact` removes the spaces, as beacon.baselines.answer_parser
reads it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from beacon.baselines.scoring import image_points
from beacon.data.stage1 import direction_bin
from beacon.foundation.grounded_views import CATEGORY_NAMES, COLOUR_NAMES, GroundedViews
from beacon.geometry import VIEW_NAMES

KINDS = ("point", "view", "colour", "category", "where", "count", "nearer", "describe", "caption")
DRAWN = KINDS[:-1]  # the kinds drawn at random; a caption of every view opens a conversation when asked for
CAPTIONED = 4  # pieces a caption names per view, the most visible first
TEMPLATES = {
    "point": "point to the {name}",
    "view": "which view shows the {name} ?",
    "colour": "what colour is the {category} ?",
    "category": "what is the {colour} thing ?",
    "where": "where is the {name} ?",
    "count": "how many {category} can you see ?",
    "nearer": "is the {name} nearer than the {other} ?",
    "describe": "what does the {view} view show ?",
    "caption": "describe the views",
}
QUESTION, ANSWER = "question :", "answer :"
#: Words the questions and answers use beyond the procedural vocabulary (the tokenizer needs them).
WORDS: tuple[str, ...] = (
    *sorted({w for t in TEMPLATES.values() for w in re.findall(r"\w+|[^\w\s]+", t) if "{" not in w}),
    *QUESTION.split(),
    *ANSWER.split(),
    "yes",
    "no",
    "nothing",
    "[",
    "]",
    "(",
    ")",
    *(f"{k:02d}" for k in range(100)),
)


@dataclass
class QA:
    """One question about observation ``index``; ``slot`` the furniture it is about (−1: none), ``view`` the view
    a pointing answer names."""

    index: int
    kind: str
    question: str
    answer: str
    slot: int = -1
    view: int = -1


def point_answer(view: int, u: float, v: float) -> str:
    return f"{view} : [ ( {min(u, 0.99):.2f} , {min(v, 0.99):.2f} ) ]"


def compact(text: str) -> str:
    """A decoded answer with its spaces removed: ``"2 : [ ( 0 . 41 , 0 . 62 ) ]"`` -> ``"2:[(0.41,0.62)]"``."""
    return re.sub(r"\s+", "", text)


def _name(views: GroundedViews, index: int, slot: int) -> str:
    return f"{COLOUR_NAMES[views.colour[index, slot]]} {CATEGORY_NAMES[views.category[index, slot]]}"


def caption(views: GroundedViews, index: int) -> QA:
    """``describe the views`` -> ``"front : red chair , blue table . left : nothing . back : … . right : …"``."""
    parts = []
    for view, name in enumerate(VIEW_NAMES):
        shown = sorted(
            (s for s in views.objects(index) if views.pixels[index, s, view] > 0),
            key=lambda s: -views.pixels[index, s, view],
        )
        parts.append(f"{name} : " + (" , ".join(_name(views, index, s) for s in shown[:CAPTIONED]) or "nothing"))
    return QA(index, "caption", TEMPLATES["caption"], " . ".join(parts))


def questions(
    views: GroundedViews, index: int, rng: np.random.Generator, turns: int, caption_first: bool = False
) -> list[QA]:
    """Up to ``turns`` questions about observation ``index`` (kinds drawn uniformly among those it allows), the
    first of them the caption of every view when ``caption_first``."""
    out: list[QA] = [caption(views, index)] if caption_first and turns else []
    slots = views.objects(index)
    names = [_name(views, index, s) for s in slots]
    unique = [s for s, n in zip(slots, names, strict=True) if names.count(n) == 1]
    categories = [int(views.category[index, s]) for s in slots]
    colours = [int(views.colour[index, s]) for s in slots]
    for _ in range(turns * 4):
        if len(out) == turns:
            break
        kind = DRAWN[rng.integers(len(DRAWN))]
        qa = _one(views, index, kind, rng, unique, slots, categories, colours)
        if qa is not None and all(qa.question != other.question for other in out):
            out.append(qa)
    return out


def _one(views, index, kind, rng, unique, slots, categories, colours) -> QA | None:
    if kind in ("point", "view", "where"):
        if not unique:
            return None
        slot = int(rng.choice(unique))
        name = _name(views, index, slot)
        best = int(np.argmax(views.pixels[index, slot]))
        if kind == "point":
            u, v = views.point[index, slot, best]
            return QA(index, kind, TEMPLATES[kind].format(name=name), point_answer(best, u, v), slot, best)
        if kind == "view":
            return QA(index, kind, TEMPLATES[kind].format(name=name), VIEW_NAMES[best], slot, best)
        xy = views.xy[index, slot]
        metres = round(float(np.hypot(*xy)) * 2) / 2
        return QA(index, kind, TEMPLATES[kind].format(name=name), f"{direction_bin(xy)} , {metres:.1f} meters", slot)
    if kind == "colour":
        once = [s for s, c in zip(slots, categories, strict=True) if categories.count(c) == 1]
        if not once:
            return None
        slot = int(rng.choice(once))
        category = CATEGORY_NAMES[views.category[index, slot]]
        return QA(index, kind, TEMPLATES[kind].format(category=category), COLOUR_NAMES[views.colour[index, slot]], slot)
    if kind == "category":
        once = [s for s, c in zip(slots, colours, strict=True) if colours.count(c) == 1]
        if not once:
            return None
        slot = int(rng.choice(once))
        colour = COLOUR_NAMES[views.colour[index, slot]]
        answer = CATEGORY_NAMES[views.category[index, slot]]
        return QA(index, kind, TEMPLATES[kind].format(colour=colour), answer, slot)
    if kind == "count":
        present = rng.random() < 0.5 and categories  # half the time a category in view, else any
        category = int(rng.choice(categories)) if present else int(rng.integers(len(CATEGORY_NAMES)))
        count = categories.count(category)
        return QA(index, kind, TEMPLATES[kind].format(category=CATEGORY_NAMES[category]), str(count))
    if kind == "nearer":
        if len(unique) < 2:
            return None
        first, second = (int(s) for s in rng.choice(unique, size=2, replace=False))
        nearer = np.hypot(*views.xy[index, first]) < np.hypot(*views.xy[index, second])
        question = TEMPLATES[kind].format(name=_name(views, index, first), other=_name(views, index, second))
        return QA(index, kind, question, "yes" if nearer else "no", first)
    view = int(rng.integers(len(VIEW_NAMES)))
    shown = sorted((s for s in slots if views.pixels[index, s, view] > 0), key=lambda s: -views.pixels[index, s, view])
    answer = " , ".join(_name(views, index, s) for s in shown[:3]) or "nothing"
    return QA(index, kind, TEMPLATES[kind].format(view=VIEW_NAMES[view]), answer)


def question_set(views: GroundedViews, turns: int, seed: int, caption_share: float = 0.0) -> list[list[QA]]:
    """``turns`` questions for every observation of ``views``, deterministic from ``seed`` (:func:`questions`); a
    share ``caption_share`` of them (drawn at random) opens with the caption."""
    rng = np.random.default_rng(seed)
    return [questions(views, index, rng, turns, bool(rng.random() < caption_share)) for index in range(len(views))]


def in_mask(views: GroundedViews, qa: QA, answer: str) -> tuple[bool, bool]:
    """Whether a decoded pointing ``answer`` names the right view, and whether its point lies on the piece's
    mask there (any view's mask of the piece counts: the question names the piece, not a view)."""
    points = image_points({"answer": compact(answer)})
    if not points or points[0].view >= views.instance.shape[1]:
        return False, False
    first = points[0]
    height, width = views.instance.shape[2:4]
    row, col = min(int(first.v * height), height - 1), min(int(first.u * width), width - 1)
    instance = views.object_instance[qa.index, qa.slot]
    return first.view == qa.view, bool(views.instance[qa.index, first.view, row, col] == instance)

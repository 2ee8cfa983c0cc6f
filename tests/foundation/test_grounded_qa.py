"""Grounded questions from a hand-made furniture table, the mask point, and scoring a pointing answer."""

from __future__ import annotations

import numpy as np
import pytest

from beacon.foundation.grounded_qa import (
    DRAWN,
    QA,
    WORDS,
    caption,
    compact,
    in_mask,
    point_answer,
    question_set,
    questions,
)
from beacon.foundation.grounded_views import CATEGORY_NAMES, COLOUR_NAMES, SLOTS, GroundedViews, mask_point
from beacon.models.vlm.tokenizer import build_tokenizer

SIZE = 8


def _views(pieces: list[tuple[str, str, tuple[float, float], dict[int, tuple[int, int]]]]) -> GroundedViews:
    """One observation of 4 views of SIZE²; each piece: category, colour, agent xy, {view: (row, col)} of a 2×2
    block of its mask (instance id 100 + its slot)."""
    n, views = 1, 4
    instance = np.full((n, views, SIZE, SIZE), -1, np.int16)
    table = {
        "category": np.full((n, SLOTS), -1, np.int8),
        "colour": np.full((n, SLOTS), -1, np.int8),
        "object_instance": np.full((n, SLOTS), -1, np.int16),
        "xy": np.zeros((n, SLOTS, 2), np.float32),
        "pixels": np.zeros((n, SLOTS, views), np.int32),
        "point": np.zeros((n, SLOTS, views, 2), np.float32),
    }
    for slot, (category, colour, xy, blocks) in enumerate(pieces):
        table["category"][0, slot] = CATEGORY_NAMES.index(category)
        table["colour"][0, slot] = COLOUR_NAMES.index(colour)
        table["object_instance"][0, slot] = 100 + slot
        table["xy"][0, slot] = xy
        for view, (row, col) in blocks.items():
            instance[0, view, row : row + 2, col : col + 2] = 100 + slot
            table["pixels"][0, slot, view] = 4
            table["point"][0, slot, view] = mask_point(instance[0, view] == 100 + slot)
    return GroundedViews(
        rgb=np.zeros((n, views, SIZE, SIZE, 3), np.uint8),
        depth=np.ones((n, views, SIZE, SIZE), np.float16),
        intrinsics=np.tile(np.eye(3, dtype=np.float32), (n, views, 1, 1)),
        cam_to_agent=np.tile(np.eye(4, dtype=np.float32), (n, views, 1, 1)),
        instance=instance,
        **table,
    )


PIECES = [
    ("chair", "red", (2.0, 0.0), {0: (2, 2)}),  # front, 2 m
    ("table", "blue", (0.0, -3.2), {3: (4, 4)}),  # right, 3.2 m
    ("chair", "black", (-1.0, 1.0), {1: (0, 6), 2: (6, 0)}),
]


def _all(views: GroundedViews, seed: int = 0) -> list[QA]:
    return questions(views, 0, np.random.default_rng(seed), turns=200)


def test_the_answers_by_hand() -> None:
    views = _views(PIECES)
    asked = {qa.question: qa.answer for qa in _all(views)}
    assert asked["point to the red chair"] == "0 : [ ( 0.31 , 0.31 ) ]"  # pixel (2, 2) of 8: (2 + 0.5) / 8
    assert asked["which view shows the blue table ?"] == "right"
    assert asked["where is the red chair ?"] == "Front , 2.0 meters"
    assert asked["where is the blue table ?"] == "Right , 3.0 meters"  # 3.2 m to the half metre
    assert asked["what colour is the table ?"] == "blue"
    assert "what colour is the chair ?" not in asked  # two chairs: the question would be ambiguous
    assert asked["what is the red thing ?"] == "chair"
    assert asked.get("how many chair can you see ?", "2") == "2"
    assert asked["is the red chair nearer than the blue table ?"] == "yes"
    assert asked["is the blue table nearer than the red chair ?"] == "no"
    assert asked["what does the front view show ?"] == "red chair"
    assert asked.get("what does the back view show ?", "black chair") == "black chair"


def test_the_caption_names_what_each_view_shows_and_opens_a_conversation() -> None:
    views = _views(PIECES)
    expected = "front : red chair . left : black chair . back : black chair . right : blue table"
    assert caption(views, 0).answer == expected
    first = questions(views, 0, np.random.default_rng(0), turns=3, caption_first=True)
    assert first[0] == caption(views, 0) and len(first) == 3 and first[1].kind != "caption"
    assert all(qa.kind != "caption" for qa in _all(views))


def test_a_name_two_pieces_share_is_never_asked_about() -> None:
    views = _views([*PIECES, ("chair", "red", (1.0, 1.0), {2: (2, 4)})])
    named = [qa for qa in _all(views) if qa.kind in ("point", "view", "where", "nearer")]
    assert named and not any("red chair" in qa.question for qa in named)


def test_question_sets_are_deterministic_and_every_word_is_known() -> None:
    views = _views(PIECES)
    assert question_set(views, 8, 3) == question_set(views, 8, 3)
    assert question_set(views, 8, 3, caption_share=1.0)[0][0] == caption(views, 0)
    assert all(qa.kind != "caption" for qa in question_set(views, 8, 3)[0])
    tokenizer = build_tokenizer(extra_words=WORDS)
    kinds = set()
    for qa in _all(views, seed=1):
        kinds.add(qa.kind)
        ids = tokenizer(f"{qa.question} {qa.answer}", add_special_tokens=False)["input_ids"]
        assert tokenizer.unk_token_id not in ids, (qa.question, qa.answer)
    assert kinds == set(DRAWN)


def test_the_mask_point_lies_on_the_mask_even_when_the_centroid_does_not() -> None:
    ring = np.zeros((9, 9), bool)
    ring[1:8, 1:8] = True
    ring[3:6, 3:6] = False  # the centroid (4, 4) is in the hole
    u, v = mask_point(ring)
    assert ring[int(v * 9), int(u * 9)]
    rng = np.random.default_rng(0)
    for _ in range(50):
        mask = rng.random((7, 11)) < 0.2
        if mask.any():
            u, v = mask_point(mask)
            assert mask[int(v * 7), int(u * 11)]


@pytest.mark.parametrize(
    ("answer", "expected"),
    [
        ("0 : [ ( 0 . 31 , 0 . 31 ) ]", (True, True)),  # as the word-level tokenizer decodes it
        ("0 : [ ( 0 . 90 , 0 . 90 ) ]", (True, False)),
        ("1 : [ ( 0 . 31 , 0 . 31 ) ]", (False, False)),
        ("red chair", (False, False)),
    ],
)
def test_a_pointing_answer_is_scored_on_the_mask(answer, expected) -> None:
    views = _views(PIECES)
    qa = next(q for q in _all(views) if q.question == "point to the red chair")
    assert in_mask(views, qa, answer) == expected
    assert compact(point_answer(2, 0.414, 0.999)) == "2:[(0.41,0.99)]"


def test_patch_labels_by_hand() -> None:
    import torch

    from beacon.foundation.vlm import patch_labels

    instance = torch.full((1, 1, 4, 4), -1)
    instance[0, 0, 1, 1] = 7  # the centre of the top-left 2 × 2 patch
    instance[0, 0, 3, 3] = 9  # a piece the table does not hold
    instance[0, 0, 1, 2:] = 7  # the top-right patch's centre (1, 3) too
    table_instance, table_label = torch.tensor([[7, -1]]), torch.tensor([[3, -1]])
    expected = torch.tensor([[[[4, 4], [0, 0]]]])  # label 3 + 1; no piece (−1 never matches the empty slot) -> 0
    assert torch.equal(patch_labels(instance, table_instance, table_label, 2), expected)

"""Bad input at the DataModule / model boundary: each refused with a message naming the argument, or repaired and
counted; property tests that the rigidity check accepts every rigid transform and nothing else."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from beacon.data.validate import InputError, check_batch, check_rigid
from beacon.geometry import rig


def _batch(b: int = 2, v: int = 4, size: int = 16) -> dict:
    intrinsics, cam_to_agent = rig(v, size=(size, size))
    return {
        "rgb": torch.zeros(b, v, 3, size, size, dtype=torch.uint8),
        "depth": torch.full((b, v, size, size), 2.0),
        "intrinsics": intrinsics.expand(b, -1, -1, -1).clone(),
        "cam_to_agent": cam_to_agent.expand(b, -1, -1, -1).clone(),
        "instruction": ["go behind the red sofa"] * b,
    }


def test_a_valid_batch_passes_unchanged() -> None:
    batch = _batch()
    checked = check_batch(batch, num_views=4)
    assert checked["invalid_depth"] == 0 and checked["depth"] is batch["depth"]


def test_invalid_depth_is_zeroed_and_counted() -> None:
    batch = _batch()
    batch["depth"][0, 1, 2, 3] = float("nan")
    batch["depth"][1, 0, 0, 0] = float("inf")
    batch["depth"][1, 3, 5, 5] = -1.0
    with pytest.warns(UserWarning, match="3 depth values"):
        checked = check_batch(batch)
    assert checked["invalid_depth"] == 3
    assert checked["depth"][0, 1, 2, 3] == 0 and checked["depth"][1, 3, 5, 5] == 0
    assert torch.isfinite(checked["depth"]).all() and torch.isnan(batch["depth"][0, 1, 2, 3]), "input not mutated"


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda b: b.update(rgb=b["rgb"].float()), "rgb must be uint8"),
        (lambda b: b.update(rgb=b["rgb"][:, :, :2]), r"rgb must be \(B, V, 3, H, W\)"),
        (lambda b: b.update(depth=b["depth"][..., :8]), r"depth must be \(B, V, H, W\)"),
        (lambda b: b.update(depth=b["depth"].long()), "depth must be floating point"),
        (lambda b: b.update(intrinsics=b["intrinsics"][:, :3]), "intrinsics must be"),
        (lambda b: b["intrinsics"].__setitem__((0, 0, 0, 0), -5.0), "positive focal lengths"),
        (lambda b: b["cam_to_agent"].__setitem__((0, 2, 0, 0), 2.0), "not rigid"),
        (lambda b: b["cam_to_agent"].__setitem__((1, 1, 3, 0), 0.5), "bottom row"),
        (lambda b: b["cam_to_agent"].__setitem__((0, 0, 0, 3), float("nan")), "NaN or infinite"),
        (lambda b: b.update(instruction=["go left", "  "]), r"instructions \[1\] are empty"),
        (lambda b: b.update(instruction=["go left"]), "instruction must be a list of 2 strings"),
        (lambda b: b.pop("depth"), "the batch has no 'depth'"),
    ],
)
def test_bad_input_is_refused_with_the_argument_named(change, message) -> None:
    batch = _batch()
    change(batch)
    with pytest.raises(InputError, match=message):
        check_batch(batch)


def test_a_wrong_number_of_views_is_refused() -> None:
    with pytest.raises(InputError, match="the model takes 4 views, got 3"):
        check_batch(_batch(v=3), num_views=4)


def test_a_reflection_is_refused() -> None:
    transform = torch.eye(4)
    transform[0, 0] = -1.0
    with pytest.raises(InputError, match="reflection"):
        check_rigid(transform)


def _rotation(yaw: float, pitch: float, roll: float) -> torch.Tensor:
    cy, sy, cp, sp, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (math.cos, math.sin))
    z = torch.tensor([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]], dtype=torch.float64)
    y = torch.tensor([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]], dtype=torch.float64)
    x = torch.tensor([[1, 0, 0], [0, cr, -sr], [0, sr, cr]], dtype=torch.float64)
    return z @ y @ x


angles = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, st.lists(st.floats(-50, 50, allow_nan=False), min_size=3, max_size=3))
def test_every_rigid_transform_passes(yaw, pitch, roll, translation) -> None:
    transform = torch.eye(4, dtype=torch.float64)
    transform[:3, :3] = _rotation(yaw, pitch, roll)
    transform[:3, 3] = torch.tensor(translation, dtype=torch.float64)
    check_rigid(transform.float())


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, st.floats(1.01, 3.0), st.integers(0, 2))
def test_a_scaled_axis_never_passes(yaw, pitch, roll, scale, axis) -> None:
    transform = torch.eye(4, dtype=torch.float64)
    stretch = torch.ones(3, dtype=torch.float64)
    stretch[axis] = scale
    transform[:3, :3] = _rotation(yaw, pitch, roll) * stretch
    with pytest.raises(InputError, match="not rigid"):
        check_rigid(transform)


def test_instructions_unknown_words_and_over_long_ones_warn_and_empty_ones_fail() -> None:
    from beacon.config import compose
    from beacon.geometry import BEVGrid
    from beacon.models.composed import build_vlm

    cfg = compose(["experiment=smoke"])
    vlm = build_vlm(cfg.model, BEVGrid(float(cfg.data.grid.extent_m), float(cfg.data.grid.cell_m)))
    with pytest.warns(UserWarning, match="2 of 5 tokens .* unknown"):
        tokens = vlm.tokenize(["go behind the zorblax quuxcouch"])
    assert (tokens["input_ids"] == vlm.tokenizer.unk_token_id).sum() == 2
    long = " ".join(["left"] * (vlm.max_instruction_tokens + 10))
    with pytest.warns(UserWarning, match=f"{vlm.max_instruction_tokens + 10} tokens truncated"):
        tokens = vlm.tokenize([long])
    assert int(tokens["instruction_mask"].sum()) == vlm.max_instruction_tokens + 1  # the words kept and [NAV]
    with pytest.raises(ValueError, match="empty"):
        vlm.tokenize(["   "])

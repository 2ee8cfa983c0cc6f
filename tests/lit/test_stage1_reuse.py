"""beacon.lit.stage1_reuse: which configs share a Stage 1, and which finished sibling a job takes it from."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beacon.config import compose
from beacon.lit.stage1_reuse import adopt_stage1, finished_stage1_like, forget_stage1, record_stage1, stage1_recipe

SOURCE = "0123abc"


def _recipe(tiny_dataset: Path, *overrides: str, source: str | None = SOURCE) -> dict | None:
    return stage1_recipe(compose([f"data.root={tiny_dataset}", *overrides]), source)


def test_stage2_only_changes_share_a_stage1_and_what_stage1_computes_from_does_not(tiny_dataset) -> None:
    base = _recipe(tiny_dataset)
    assert base is not None and base["source"] == SOURCE and base["threads"] >= 1
    shared = (
        "experiment=full_referent_rgb",  # another decoder, loss and image branch: Stage 2 only
        "+ablation=no_gate",
        "optim.stage2.max_steps=7",
        "data.loader.num_workers=0",
        "trainer.enable_progress_bar=false",
        "train_images.every_n_steps=0",
        "run_name=elsewhere",
    )
    for override in shared:
        assert _recipe(tiny_dataset, override)["sha256"] == base["sha256"], override
    differs = (
        "seed=1",
        "optim.stage1.lr=1e-3",
        "optim.stage1.max_steps=7",
        "model.vlm.text_layers=3",
        "model/pos3d=none",
        "trainer.precision=bf16-mixed",
        "data.loader.observation_group=4",
    )
    for override in differs:
        assert _recipe(tiny_dataset, override)["sha256"] != base["sha256"], override
    assert _recipe(tiny_dataset, source="0123abc+00ff")["sha256"] != base["sha256"]  # uncommitted changes


def test_no_recipe_without_a_stage1_a_checkout_or_a_dataset(tiny_dataset, tmp_path) -> None:
    assert _recipe(tiny_dataset, "stages=[stage2]") is None
    assert _recipe(tiny_dataset, source=None) is None
    assert stage1_recipe(compose([f"data.root={tmp_path / 'nothing'}"]), SOURCE) is None


def _finished(run: Path, recipe: dict, checkpoint: bytes = b"weights") -> None:
    (run / "stage1" / "checkpoints").mkdir(parents=True)
    (run / "stage1" / "checkpoints" / "last.ckpt").write_bytes(checkpoint)
    record_stage1(run, recipe)


def test_a_job_takes_the_first_finished_sibling_with_its_recipe_and_copies_its_checkpoint(tmp_path) -> None:
    mine, other = {"sha256": "a" * 64}, {"sha256": "b" * 64}
    _finished(tmp_path / "b-job", mine, b"from b")
    _finished(tmp_path / "c-job", mine, b"from c")
    _finished(tmp_path / "a-job", other, b"other recipe")
    unfinished = tmp_path / "0-job" / "stage1"  # its recipe, but no checkpoint
    unfinished.mkdir(parents=True)
    (unfinished / "recipe.json").write_text(json.dumps(mine))
    (tmp_path / "0-broken" / "stage1").mkdir(parents=True)
    (tmp_path / "0-broken" / "stage1" / "recipe.json").write_text("{not json")
    run = tmp_path / "new-job"
    assert finished_stage1_like(run, mine) == (tmp_path / "b-job" / "stage1").resolve()
    assert finished_stage1_like(run, {"sha256": "c" * 64}) is None
    assert finished_stage1_like(tmp_path / "b-job", mine) == (tmp_path / "c-job" / "stage1").resolve()  # not itself
    copied = adopt_stage1(finished_stage1_like(run, mine), run)
    assert copied == run / "stage1" / "checkpoints" / "last.ckpt" and copied.read_bytes() == b"from b"
    assert not list(run.rglob("*.partial"))
    assert json.loads((tmp_path / "b-job" / "stage1" / "recipe.json").read_text()) == mine
    # a Stage 1 about to train again is not taken meanwhile
    forget_stage1(tmp_path / "b-job")
    assert finished_stage1_like(run, mine) == (tmp_path / "c-job" / "stage1").resolve()
    forget_stage1(tmp_path / "never-trained")  # nothing to forget


@pytest.mark.parametrize("parent_exists", [True, False])
def test_a_job_alone_finds_nothing(tmp_path, parent_exists: bool) -> None:
    parent = tmp_path / "runs" if parent_exists else tmp_path / "absent"
    if parent_exists:
        parent.mkdir()
    assert finished_stage1_like(parent / "job", {"sha256": "a" * 64}) is None

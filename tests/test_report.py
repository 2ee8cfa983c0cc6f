"""beacon.report's rows: one recipe over distinct seeds, or a refusal that names what differs; seeds evaluated on
different datasets named under the table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from beacon.report import recipe, report


def _metrics(geo: float, data: str = "d0") -> dict:
    """A seed's metrics.json: 1200 val samples, 400 occluded, 600 landmark, evaluated on the dataset ``data``."""
    block = {"geo_acc_mean": geo, "euc_acc_mean": geo, "geo_acc_snap_mean": geo, "sir": 1.0, "count": 1200}
    return {
        "val": block,
        "val_occluded": {**block, "count": 400},
        "by_family": {"landmark": {**block, "count": 600}},
        "chance": {"random_object": {"geo_acc_mean": 17.65}, "random_traversable": {"geo_acc_mean": 4.44}},
        "provenance": {"data_manifest_hash": data},
    }


def _config(seed: int, **changes) -> dict:
    config = {
        "experiment_name": "full",
        "ablation_name": "none",
        "seed": seed,
        "run_name": f"full-none-s{seed}",
        "stages": ["stage2"],
        "paths": {"root_dir": "."},
        "trainer": {"precision": "32-true", "log_every_n_steps": 10},
        "optim": {"stage2": {"max_steps": 150, "batch_size": 8, "lr": 5e-4}},
        "data": {"root": "./data/procedural", "loader": {"num_workers": 1, "observation_group": 1}},
    }
    for dotted, value in changes.items():
        node = config
        *parents, leaf = dotted.split("__")
        for key in parents:
            node = node[key]
        node[leaf] = value
    return config


def _job(root: Path, name: str, config: dict, metrics: dict) -> None:
    (root / name).mkdir(parents=True)
    (root / name / "config.yaml").write_text(yaml.safe_dump(config))
    (root / name / "metrics.json").write_text(json.dumps(metrics))


def test_recipe_drops_only_where_and_how_a_job_ran() -> None:
    config = _config(3, paths__root_dir="/elsewhere", data__root="/other/data", trainer__log_every_n_steps=50)
    assert recipe(config) == {
        "experiment_name": "full",
        "ablation_name": "none",
        "stages": ["stage2"],
        "trainer.precision": "32-true",
        "optim.stage2.max_steps": 150,
        "optim.stage2.batch_size": 8,
        "optim.stage2.lr": 5e-4,
        "data.loader.observation_group": 1,
    }


def test_seeds_that_ran_in_different_places_are_pooled(tmp_path) -> None:
    _job(tmp_path, "a", _config(0), _metrics(10.0))
    _job(tmp_path, "b", _config(1, data__root="/mnt/data", data__loader__num_workers=4), _metrics(20.0))
    results = report(tmp_path, tmp_path / "out")
    assert results["full"]["val"]["geo_acc_mean"]["seeds"] == 2
    assert results["full"]["val"]["geo_acc_mean"]["mean"] == pytest.approx(15.0)
    assert results["full"]["datasets"] == ["d0"]
    assert "different datasets" not in (tmp_path / "out" / "results.md").read_text()


def test_jobs_of_two_recipes_in_one_row_are_refused_naming_the_key(tmp_path) -> None:
    _job(tmp_path, "fp32", _config(0), _metrics(10.0))
    _job(tmp_path, "bf16", _config(1, trainer__precision="bf16-mixed"), _metrics(20.0))
    with pytest.raises(SystemExit) as refused:
        report(tmp_path, tmp_path / "out")
    message = str(refused.value)
    assert "row 'full'" in message and "trainer.precision" in message
    assert "bf16-mixed in bf16" in message and "32-true in fp32" in message
    assert not (tmp_path / "out" / "results.md").exists()


def test_a_key_only_one_job_has_is_a_difference(tmp_path) -> None:
    _job(tmp_path, "old", _config(0), _metrics(10.0))
    _job(tmp_path, "new", _config(1, optim__stage2__head_lr_multiplier=1.0), _metrics(20.0))
    with pytest.raises(SystemExit, match=r"optim\.stage2\.head_lr_multiplier: 1\.0 in new, <absent> in old"):
        report(tmp_path, tmp_path / "out")


def test_two_runs_of_one_seed_are_not_two_seeds(tmp_path) -> None:
    _job(tmp_path, "first", _config(0), _metrics(10.0))
    _job(tmp_path, "again", _config(0), _metrics(12.0))
    with pytest.raises(SystemExit, match=r"row 'full': seed 0 is in 2 jobs \(again, first\)"):
        report(tmp_path, tmp_path / "out")


def test_seeds_on_different_datasets_are_named_under_the_table(tmp_path) -> None:
    _job(tmp_path, "s0", _config(0), _metrics(10.0, data="aaaa"))
    _job(tmp_path, "s1", _config(1), _metrics(20.0, data="bbbb"))
    results = report(tmp_path, tmp_path / "out")
    assert results["full"]["datasets"] == ["aaaa", "bbbb"]
    text = (tmp_path / "out" / "results.md").read_text()
    assert "Rows whose seeds were evaluated on different datasets (data fingerprints): full (aaaa, bbbb)." in text

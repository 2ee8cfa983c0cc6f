"""The grounding probe: its lifted inputs, and a short run end to end on the tiny dataset."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.geometry import BEVGrid
from tests import processes

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes

PROBE = Path(__file__).resolve().parents[2] / "experiments" / "grounding" / "probe.py"


def test_lifted_colour_is_the_views_colour_and_coverage_marks_the_cells_points_reach(tiny_dataset) -> None:
    from probe import lift_observation_features

    grid = BEVGrid(6.4, 0.2)
    batch = collate([open_split(tiny_dataset, "val")[0]])
    batch["rgb"] = torch.zeros_like(batch["rgb"])
    batch["rgb"][:, :, 0] = 255  # every view pure red
    for stride in (1, 4):
        lifted = lift_observation_features(batch, grid, stride)[0]
        covered = lifted[4] > 0
        assert covered.any() and torch.equal(lifted[4][covered], torch.ones(int(covered.sum())))
        assert torch.allclose(lifted[0][covered], torch.ones(int(covered.sum())))
        assert lifted[1:3][:, covered].abs().max() == 0 and lifted[:, ~covered].abs().max() == 0
        assert ((lifted[3] >= 0) & (lifted[3] <= 1)).all()
        # the obstacle pixels' colour: pure red wherever some pixel above the floor landed, 0 elsewhere
        raised = lifted[3] > 0
        assert raised.any() and torch.allclose(lifted[5][raised], torch.ones(int(raised.sum())), atol=1e-5)
        assert lifted[6:8].abs().max() == 0 and lifted[5][~raised].abs().max() == 0
        # the height bands partition the raised points (the lift keeps heights below 2.0 m, inside the last band)
        bands = lifted[8:13]
        assert bands.shape[0] == 5 and (bands >= 0).all()
        assert torch.allclose(bands.sum(0), lifted[3], atol=1e-5)
        assert lifted.shape[0] == 14
        if stride == 1:  # no point above 2.15 m is lifted up to 2.0 m (a pooled 4 × 4 block can mix them in)
            assert lifted[13].abs().max() == 0


def test_lifted_up_to_the_wall_tops_only_walls_reach_above_the_tallest_furniture(tiny_dataset) -> None:
    from probe import WALL_M, WALLS_Z_MAX_M, lift_observation_features

    from beacon.sim.procedural.catalogue import CATEGORIES

    assert max(c.height[1] for c in CATEGORIES) < WALL_M < WALLS_Z_MAX_M
    grid = BEVGrid(6.4, 0.2)
    batch = collate([open_split(tiny_dataset, "val")[k] for k in range(4)])
    low, high = lift_observation_features(batch, grid), lift_observation_features(batch, grid, z_max=WALLS_Z_MAX_M)
    wall = high[:, 13]
    assert (wall > 0).any() and (wall <= high[:, 3] + 1e-5).all()  # wall points are raised points
    # lifting higher adds points only: every cell the low lift covers is covered, and the new ones hold wall points
    newly = (high[:, 4] > 0) & (low[:, 4] == 0)
    assert not ((low[:, 4] > 0) & (high[:, 4] == 0)).any() and (wall[newly] > 0).all()


def test_category_channels_are_each_cells_share_of_pixels_showing_that_category(tiny_dataset) -> None:
    from probe import CATEGORY_CHANNELS, lift_observation_features

    grid = BEVGrid(6.4, 0.2)
    sample = open_split(tiny_dataset, "val")[0]
    batch = collate([sample])
    batch["category"] = torch.from_numpy(sample["category"])[None]
    lifted = lift_observation_features(batch, grid)[0]
    plain = lift_observation_features(collate([sample]), grid)[0]
    assert lifted.shape[0] == plain.shape[0] + CATEGORY_CHANNELS and torch.equal(lifted[:14], plain)
    shares, covered = lifted[14:], lifted[4] > 0
    assert (shares >= 0).all() and (shares.sum(0) <= 1 + 1e-5).all() and shares[:, ~covered].abs().max() == 0
    assert shares.sum(0).max() > 0.5  # some cell is mostly furniture
    batch["category"] = torch.full_like(batch["category"], 3)  # every pixel the third category
    uniform = lift_observation_features(batch, grid)[0]
    assert torch.allclose(uniform[14 + 2], covered.float()) and uniform[14:16].abs().max() == 0


def test_the_rule_picks_the_named_category_in_the_named_colour() -> None:
    from probe import FIRST_CATEGORY, rule_located

    from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS

    grid = BEVGrid(6.4, 0.2)
    names = [c.name for c in CATEGORIES]
    bev = torch.zeros(1, FIRST_CATEGORY + len(CATEGORIES), grid.size, grid.size)
    for xy, name, colour in (
        ((2.0, 0.0), "chair", "red"),
        ((-2.0, 0.0), "chair", "blue"),
        ((0.0, 2.0), "lamp", "gray"),
    ):
        row, col = (int(c) for c in grid.xy_to_cell(torch.tensor(xy)))
        bev[0, 3, row, col] = 1.0  # raised
        bev[0, 5:8, row, col] = torch.tensor(COLOURS[colour]) * 0.9  # a little shaded
        bev[0, FIRST_CATEGORY + names.index(name), row, col] = 1.0
    samples = [
        {"instruction": "go behind the red chair", "referred_xy": [[2.0, 0.0]]},  # hit
        {"instruction": "stand left of the blue chair", "referred_xy": [[-2.1, 0.3]]},  # hit
        {"instruction": "go behind the red chair", "referred_xy": [[-2.0, 0.0]]},  # the data says blue: a miss
        {"instruction": "go behind the lamp", "referred_xy": [[0.0, 2.0]]},  # hit, only with the category channels
        {"instruction": "turn left", "referred_xy": []},  # not a landmark sample
    ]
    data = {"bev": bev, "owner": torch.zeros(len(samples), dtype=torch.long), "samples": samples}
    assert rule_located(data, grid, categories=True) == {"located": 75.0, "count": 4}
    colour_only = rule_located(data, grid, categories=False)
    assert colour_only["count"] == 3 and abs(colour_only["located"] - 200 / 3) < 1e-9


def test_a_subset_keeps_the_first_samples_and_the_observations_they_own() -> None:
    from probe import subset

    data = {"bev": torch.arange(3.0), "owner": torch.tensor([0, 0, 1, 1, 2]), "samples": list("abcde")}
    first = subset(data, 3)
    assert first["samples"] == ["a", "b", "c"] and first["owner"].tolist() == [0, 0, 1]
    assert first["bev"].tolist() == [0.0, 1.0]


def test_located_by_category_counts_each_named_objects_samples() -> None:
    from probe import located_by_category

    samples = [
        {"instruction": "go behind the chair", "referred_xy": [[1.0, 0.0]]},
        {"instruction": "go behind the red chair", "referred_xy": [[2.0, 0.0]]},
        {"instruction": "walk to the space between the lamp and the chair", "referred_xy": [[0.0, 3.0], [1.0, 1.0]]},
        {"instruction": "turn left", "referred_xy": []},
    ]
    located = torch.tensor([[1.5, 0.0], [0.0, 0.0], [0.0, 2.5], [9.0, 9.0]])  # hit, miss (2 m off), hit, no object
    assert located_by_category(located, samples) == {
        "chair": {"located": 50.0, "count": 2},
        "lamp": {"located": 100.0, "count": 1},
    }


def test_the_language_model_reader_is_causal_and_summarises_at_nav() -> None:
    from probe import LanguageModelText

    torch.manual_seed(0)
    reader = LanguageModelText(vocabulary=50, width=32).eval()
    ids = torch.tensor([[5, 6, 7, 8, 9, 0], [5, 6, 7, 8, 9, 0]])
    mask = torch.tensor([[True] * 5 + [False], [True] * 5 + [False]])
    changed = ids.clone()
    changed[1, 3] = 20  # a later word: the states before it cannot see it, the summary at [NAV] (position 4) does
    with torch.no_grad():
        nav, hidden, _ = reader(torch.cat([ids[:1], changed[1:]]), mask, torch.tensor([4, 4]))
    assert torch.allclose(hidden[0, :3], hidden[1, :3], atol=1e-6)
    assert not torch.allclose(hidden[0, 3], hidden[1, 3], atol=1e-4)
    assert torch.equal(nav, hidden[:, 4]) and not torch.allclose(nav[0], nav[1], atol=1e-4)


def test_a_short_probe_run_writes_its_scores_and_its_saved_weights_score_the_same(tmp_path, tiny_dataset) -> None:
    out, again, weights = tmp_path / "probe.json", tmp_path / "again.json", tmp_path / "probe.pt"
    base = [sys.executable, str(PROBE), "--root", str(tiny_dataset)]
    probe = ["--fusion", "referent", "--referent-weight", "1", "--object-colour", "--heights", "--dilations", "1", "2"]
    probe += ["--stem-channels", "8", "--categories", "--match-scale", "8"]
    train = ["--steps", "3", "--batch", "4", "--train-eval", "6", "--out", str(out), "--save", str(weights)]
    assert processes.run([*base, *probe, *train]).returncode == 0
    result = json.loads(out.read_text())
    assert result["args"]["fusion"] == "referent" and result["args"]["referent_weight"] == 1.0
    assert result["args"]["heights"] and result["args"]["dilations"] == [1, 2]
    assert result["args"]["match_scale"] == 8.0 and result["args"]["region_weight"] == 1.0
    assert [h["step"] for h in result["history"]] == [1, 2, 3]
    last = result["history"][-1]
    for key in ("all", "random_object", "located_1m"):
        assert 0.0 <= last[key] <= 100.0, key
    assert set(last) >= {"loss", "all", "landmark", "follows_swap", "corrupted_drop", "located_by_category"}
    assert all(0.0 <= h["train"]["all"] <= 100.0 for h in result["history"])  # --train-eval scores train samples
    stem = torch.load(weights)["stem.0.weight"]
    assert stem.shape == (8, 27, 3, 3)  # --stem-channels 8 over 5 + 3 object-colour + 5 height-band + 14 categories
    rule = result["rule_located"]
    assert set(rule) == {"colour", "colour_and_category"} and rule["colour_and_category"]["count"] > 0
    visible = result["named_object_visible"]
    assert visible["count"] > 0 and 0.0 <= visible["quarter"] <= visible["any"] <= 100.0
    # the saved probe scored again (--load, --steps 0) gives the trained run's last scores
    assert processes.run([*base, *probe, "--steps", "0", "--load", str(weights), "--out", str(again)]).returncode == 0
    scored = json.loads(again.read_text())["history"]
    assert [h["step"] for h in scored] == [0]
    assert {k: v for k, v in scored[0].items() if k != "step"} == {
        k: v for k, v in last.items() if k not in ("step", "loss", "train")
    }


def test_referent_supervision_needs_the_fusion_that_locates_referents(tiny_dataset) -> None:
    base = [sys.executable, str(PROBE), "--root", str(tiny_dataset), "--fusion", "xattn"]
    refusals = {  # the flag and its value, if it takes one: the message
        ("--referent-weight", "1"): "needs a fusion that locates the named objects",
        ("--match-scale", "1"): "needs --fusion referent",
        ("--fused-referent",): "needs --fusion convfuser",
        ("--nav-start-size", "1"): "needs --fusion convfuser or convfuser_second",
        ("--normalize-bev",): "needs --fusion convfuser or convfuser_second",
        ("--coordinates",): "needs --fusion convfuser",
    }
    for flag, message in refusals.items():
        failed = processes.run([*base, *flag])
        assert failed.returncode == 2 and message in failed.stderr, flag
    failed = processes.run([*base[:-1], "convfuser", "--referent-weight", "1"])  # the paper's decoder alone: no
    assert failed.returncode == 2 and "convfuser --fused-referent" in failed.stderr


def test_the_papers_decoder_with_its_fused_referent_trains_in_the_probe_and_locates(tmp_path, tiny_dataset) -> None:
    out = tmp_path / "probe.json"
    command = [sys.executable, str(PROBE), "--root", str(tiny_dataset), "--fusion", "convfuser", "--fused-referent"]
    command += ["--referent-weight", "1", "--steps", "2", "--batch", "4", "--out", str(out)]
    assert processes.run(command).returncode == 0
    last = json.loads(out.read_text())["history"][-1]
    assert last["step"] == 2 and 0.0 <= last["located_1m"] <= 100.0 and 0.0 <= last["all"] <= 100.0


def test_the_papers_decoders_are_built_from_their_conf_files_on_the_probes_working_grid() -> None:
    from omegaconf import OmegaConf
    from probe import CONF, FUSIONS

    from beacon.models.fusion.convfuser_second import ConvFuserSECONDDecoder

    second = FUSIONS["convfuser_second"](32, 128, 32, 3.2, 0.2)
    layout = OmegaConf.load(CONF / "model" / "fusion" / "convfuser_second.yaml")
    assert isinstance(second, ConvFuserSECONDDecoder) and second.work_stride == 1
    stages = second.backbone.stages
    assert [stage[0].out_channels for stage in stages] == list(layout.out_channels)
    assert [stage[0].stride[0] for stage in stages] == list(layout.strides)
    plain = FUSIONS["convfuser"](32, 128, 32, 3.2, 0.2, fused_referent=True)
    assert (
        plain.work_stride == 1
        and plain.fuser[0].out_channels == OmegaConf.load(CONF / "model/fusion/convfuser.yaml").fused_channels
    )
    logits = plain(torch.randn(2, 32, 32, 32), torch.randn(2, 128), None, None).logits
    assert logits.shape == (2, 32, 32)  # decoded on the probe's 32-cell grid itself
    seeded = FUSIONS["convfuser"](32, 128, 32, 3.2, 0.2, start_size=1)  # --nav-start-size 1
    assert seeded.nav_to_bev.linear.out_features == seeded.nav_to_bev.channels  # one seed cell
    assert len(seeded.nav_to_bev.up) == 5  # 1 -> 2 -> 4 -> 8 -> 16 -> 32
    for name in ("convfuser", "convfuser_second"):  # --normalize-bev
        assert isinstance(FUSIONS[name](32, 128, 32, 3.2, 0.2, normalize_bev=True).bev_norm, torch.nn.BatchNorm2d)
        assert isinstance(FUSIONS[name](32, 128, 32, 3.2, 0.2).bev_norm, torch.nn.Identity)  # their conf: off

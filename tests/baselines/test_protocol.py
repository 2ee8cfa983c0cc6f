"""The image-space protocol and baseline scoring: oracle views, floor points, JSONL predictions (perfect ones
score 100% GeoAcc and 0% SIR, far ones 100% SIR, missing ones are misses and counted), reference baselines."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import torch

from beacon.baselines.image_space import ImagePoint, floor_point, oracle_view, points_to_xy, visible_views
from beacon.baselines.scoring import predictions
from beacon.baselines.visible_floor_oracle import visible_floor_oracle
from beacon.data import open_split
from beacon.geometry import BEVGrid, project_points, rig
from tests import processes

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes


@pytest.fixture(scope="module")
def val(tiny_dataset):
    dataset = open_split(tiny_dataset, "val")
    return dataset, [dataset[i] for i in range(len(dataset))], BEVGrid(dataset.grid["extent_m"], dataset.grid["cell_m"])


def test_oracle_view_is_the_one_facing_the_target() -> None:
    _, cam_to_agent = rig(4)
    expected = {(3.0, 0.2): 0, (0.1, 2.0): 1, (-3.0, -0.5): 2, (0.3, -4.0): 3}  # front, left, back, right
    assert {xy: oracle_view(np.array(xy), cam_to_agent.numpy()) for xy in expected} == expected


def test_floor_point_inverts_the_projection_of_a_floor_point() -> None:
    intrinsics, cam_to_agent = rig(4, size=(64, 64), dtype=torch.float64)
    target = torch.tensor([[2.0, 0.3, 0.0]], dtype=torch.float64)  # on the floor, ahead
    uv, z = project_points(target, intrinsics, cam_to_agent)
    u, v = float(uv[0, 0, 0]), float(uv[0, 0, 1])
    depth = np.zeros((4, 64, 64))
    depth[0, int(v), int(u)] = float(z[0, 0])
    xy = floor_point(ImagePoint(0, u / 64, v / 64), depth, intrinsics.numpy(), cam_to_agent.numpy())
    # The pixel centre, not the exact projection, is unprojected: within a pixel's footprint (a few cm here).
    assert xy is not None and np.linalg.norm(xy - np.array([2.0, 0.3])) < 0.1
    assert floor_point(ImagePoint(1, u / 64, v / 64), depth, intrinsics.numpy(), cam_to_agent.numpy()) is None
    assert floor_point(ImagePoint(7, 0.5, 0.5), depth, intrinsics.numpy(), cam_to_agent.numpy()) is None


def test_perfect_bev_jsonl_scores_100_and_far_points_are_all_invalid(val, tmp_path) -> None:
    _, samples, grid = val
    path = tmp_path / "perfect.jsonl"
    path.write_text(
        "".join(json.dumps({"sample_id": s["sample_id"], "pred_xy": s["target_xy"].tolist()}) + "\n" for s in samples)
    )
    pred, extra = predictions("jsonl", samples, grid, [], {"path": str(path)})
    from beacon.baselines.scoring import _summaries

    scores = _summaries(pred, samples, grid)["val"]
    on_free = np.mean(
        [s["traversable"][tuple(grid.xy_to_cell(torch.as_tensor(s["target_xy"])).tolist())] for s in samples]
    )
    assert on_free == 1.0, "the construction drops targets on structure (target_not_traversable)"
    assert scores["geo_acc_mean"] == 100.0 and scores["euc_acc_mean"] == 100.0 and scores["sir"] == 0.0
    far = tmp_path / "far.jsonl"
    far.write_text("".join(json.dumps({"sample_id": s["sample_id"], "pred_xy": [50.0, -50.0]}) + "\n" for s in samples))
    pred, _ = predictions("jsonl", samples, grid, [], {"path": str(far)})
    assert _summaries(pred, samples, grid)["val"]["sir"] == 100.0
    assert extra["baseline"]["missing"] == 0 and extra["baseline"]["unparsable"] == 0


def test_image_points_answers_and_missing_lines(val, tmp_path) -> None:
    _, samples, grid = val
    oracle = [visible_floor_oracle(s) for s in samples]
    lines = []
    for k, (s, points) in enumerate(zip(samples, oracle, strict=True)):
        if k == 0 or not points:
            continue  # sample 0 has no line: a miss
        p = points[0]
        if k % 3 == 0:
            lines.append({"sample_id": s["sample_id"], "view": p.view, "answer": f"Sure: [({p.u:.6f}, {p.v:.6f})]"})
        elif k % 3 == 1:
            lines.append({"sample_id": s["sample_id"], "view": p.view, "points": [[p.u, p.v], [0.5, 0.99]]})
        else:
            lines.append({"sample_id": s["sample_id"], "view": p.view, "answer": "no idea"})  # unparsable
    path = tmp_path / "image.jsonl"
    path.write_text("\n".join(json.dumps(line) for line in lines) + "\nnot json\n")
    pred, extra = predictions("jsonl", samples, grid, [], {"path": str(path)})
    block = extra["baseline"]
    assert block["missing"] == 1 + sum(1 for k, p in enumerate(oracle) if k and not p)
    assert block["unparsable"] == len([line for line in lines if line.get("answer") == "no idea"])
    assert block["unreadable_lines"] == 1 and "best_point" in block
    direct, _, _ = points_to_xy(oracle, samples, grid)
    for k, line in enumerate(lines):
        index = next(i for i, s in enumerate(samples) if s["sample_id"] == line["sample_id"])
        if line.get("answer") != "no idea":
            assert np.allclose(pred[index], direct[index], atol=1e-3), k
        else:
            assert pred[index][0] > 1e5  # a miss lies outside the grid


def test_reference_baselines_from_the_command_line(tiny_dataset, tmp_path) -> None:
    records = open_split(tiny_dataset, "train").records()
    median = float(np.median([r["distance_m"] for r in records]))
    for name in ("straight_ahead", "visible_floor_oracle", "random_traversable"):
        out = tmp_path / name
        result = processes.run(
            [sys.executable, "-m", "beacon.eval", f"baseline={name}", f"data.root={tiny_dataset}", f"out={out}"]
        )
        assert result.returncode == 0, result.stderr[-2000:]
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["val"]["count"] == 24 and metrics["provenance"]["baseline"] == name
        predicted = [
            json.loads(line)["pred_xy"] for line in (out / "eval" / "predictions.jsonl").read_text().splitlines()
        ]
        if name == "straight_ahead":
            assert all(p == pytest.approx([median, 0.0]) for p in predicted)
        if name == "random_traversable":
            assert metrics["val"]["sir"] == 0.0  # every prediction is a traversable cell
        if name == "visible_floor_oracle":
            # the ceiling of image-space pointing: far better than the sanity baselines on visible targets
            assert metrics["val"]["euc_acc_mean"] > 50.0
    unknown = processes.run([sys.executable, "-m", "beacon.eval", "baseline=robopointt", f"data.root={tiny_dataset}"])
    assert unknown.returncode != 0 and "Available options in 'baseline'" in unknown.stderr
    assert "\tstraight_ahead\n" in unknown.stderr


def test_modes_list_the_views_a_predictor_sees(val) -> None:
    _, samples, _ = val
    sample = samples[0]
    assert visible_views(sample, "all_views") == [0, 1, 2, 3]
    assert visible_views(sample, "oracle_view") == [oracle_view(sample["target_xy"], sample["cam_to_agent"])]
    with pytest.raises(ValueError, match="mode must be one of"):
        visible_views(sample, "best_view")


def test_exported_prompts_and_all_view_answers_round_trip(val, tmp_path) -> None:
    from beacon.baselines.export_prompts import POINT_FORMAT, export_prompts

    dataset, samples, grid = val
    for mode, per_sample in (("oracle_view", 1), ("all_views", 4)):
        path = export_prompts(dataset, tmp_path / mode, mode, limit=5)
        lines = [json.loads(line) for line in path.read_text().splitlines()]
        assert [line["sample_id"] for line in lines] == [s["sample_id"] for s in samples[:5]]
        for line, sample in zip(lines, samples[:5], strict=True):
            assert len(line["views"]) == len(line["images"]) == per_sample
            assert all((tmp_path / mode / image).is_file() for image in line["images"])
            assert sample["instruction"] in line["robopoint"] and POINT_FORMAT in line["roborefer"]
            assert line["robopoint"].startswith("<image>\n")
        assert ("start your answer with the image index" in lines[0]["roborefer"]) == (mode == "all_views")
    # all-views answers name their image first: "k: [(u, v)]"
    oracle = [visible_floor_oracle(s) for s in samples]
    answers = tmp_path / "answers.jsonl"
    answers.write_text(
        "".join(
            json.dumps({"sample_id": s["sample_id"], "answer": f"image {p[0].view}: [({p[0].u:.6f}, {p[0].v:.6f})]"})
            + "\n"
            for s, p in zip(samples, oracle, strict=True)
            if p
        )
    )
    pred, extra = predictions("jsonl", samples, grid, [], {"path": str(answers)})
    direct, _, _ = points_to_xy(oracle, samples, grid)
    assert np.allclose(pred, direct, atol=1e-3) and extra["baseline"]["unparsable"] == 0


def test_a_python_predictor_sees_only_what_its_mode_allows(val) -> None:
    from beacon.baselines.image_space import ImagePointPredictor, run_predictor

    _, samples, grid = val
    seen = []

    def centre_of_first_view(views, instruction):
        seen.append([k for k, _ in views])
        return [ImagePoint(views[0][0], 0.5, 0.9), ImagePoint(9, 0.5, 0.5)]  # the second names no shown view

    assert isinstance(centre_of_first_view, ImagePointPredictor)
    oracle = run_predictor(centre_of_first_view, samples[:4], "oracle_view")
    assert seen == [[oracle_view(s["target_xy"], s["cam_to_agent"])] for s in samples[:4]]
    assert all(len(points) == 1 for points in oracle), "a point in a view it was not shown is discarded"
    seen.clear()
    run_predictor(centre_of_first_view, samples[:2], "all_views")
    assert seen == [[0, 1, 2, 3], [0, 1, 2, 3]]
    first, _, missing = points_to_xy(oracle, samples[:4], grid)
    assert first.shape == (4, 2) and missing == 0  # the bottom-centre pixel sees the floor near the robot

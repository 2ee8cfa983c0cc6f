"""The Predictor API: the same prediction as the evaluation path, batch = singles, modes by hand, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from beacon import Predictor
from beacon.data import open_split
from beacon.data.datamodule import collate
from beacon.data.validate import InputError
from beacon.geometry import BEVGrid
from beacon.predictor import heatmap_modes
from tests import processes
from tests.smoke_model import untrained_stage2


@pytest.fixture(scope="module")
def module_and_data(tiny_dataset):
    torch.manual_seed(0)
    module = untrained_stage2().eval()
    return module, open_split(tiny_dataset, "val")


def _inputs(sample: dict):
    return sample["rgb"], sample["depth"], sample["intrinsics"], sample["cam_to_agent"], sample["instruction"]


def test_predict_matches_the_evaluation_path_and_batches_match_singles(module_and_data, tmp_path) -> None:
    module, dataset = module_and_data
    samples = [dataset[i] for i in range(3)]
    with torch.no_grad():
        output = module.model(collate(samples))
        expected_xy = module.model.predict_xy(output)
        expected_p = torch.sigmoid(output.head.logits)
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, tmp_path / "m.ckpt")
    predictor = Predictor.from_checkpoint(tmp_path / "m.ckpt")
    singles = [predictor.predict(*_inputs(s)) for s in samples]
    stacked = [np.stack([s[k] for s in samples]) for k in ("rgb", "depth", "intrinsics", "cam_to_agent")]
    batched = predictor.predict(*stacked, [s["instruction"] for s in samples])
    for k, (one, many) in enumerate(zip(singles, batched, strict=True)):
        assert np.allclose(one.target_xy, expected_xy[k].numpy(), atol=1e-6)
        assert np.allclose(one.heatmap, expected_p[k].numpy(), atol=1e-5)
        assert np.allclose(many.heatmap, one.heatmap, atol=1e-5) and np.allclose(many.target_xy, one.target_xy)
        assert one.score == pytest.approx(float(one.heatmap.max()), abs=1e-6)  # the target is the argmax cell
        assert one.modes[0][:2] == pytest.approx(tuple(one.target_xy), abs=1e-6) and one.invalid_depth == 0


def test_one_observation_asked_several_instructions_encodes_its_views_once(module_and_data) -> None:
    module, dataset = module_and_data
    predictor = Predictor(module)
    rgb, depth, intrinsics, cam_to_agent, _ = _inputs(dataset[0])
    instructions = [dataset[k]["instruction"] for k in range(3)]
    singles = [predictor.predict(rgb, depth, intrinsics, cam_to_agent, text) for text in instructions]
    encoded = []
    hook = module.model.bev_encoder.register_forward_hook(lambda _m, inputs, _o: encoded.append(inputs[0].shape[0]))
    several = predictor.predict(rgb, depth, intrinsics, cam_to_agent, instructions)
    hook.remove()
    assert encoded == [1] and len(several) == 3
    for one, many in zip(singles, several, strict=True):
        assert np.allclose(many.heatmap, one.heatmap, atol=1e-5) and np.allclose(many.target_xy, one.target_xy)
    with pytest.raises(InputError, match=r"\(V, H, W, 3\)"):
        predictor.predict(rgb[None], depth[None], intrinsics[None], cam_to_agent[None], instructions[0])


def test_invalid_depth_is_counted_and_bad_inputs_are_named(module_and_data) -> None:
    module, dataset = module_and_data
    predictor = Predictor(module)
    rgb, depth, intrinsics, cam_to_agent, instruction = _inputs(dataset[0])
    broken = depth.copy()
    broken[0, :2, :2] = np.nan
    with pytest.warns(UserWarning, match="4 depth values"):
        assert predictor.predict(rgb, broken, intrinsics, cam_to_agent, instruction).invalid_depth == 4
    with pytest.raises(InputError, match="channels last"):
        predictor.predict(rgb.transpose(0, 3, 1, 2), depth, intrinsics, cam_to_agent, instruction)
    with pytest.raises(InputError, match="the model takes 4 views, got 3"):
        predictor.predict(rgb[:3], depth[:3], intrinsics[:3], cam_to_agent[:3], instruction)
    stretched = cam_to_agent.copy()
    stretched[1, :3, :3] *= 1.5
    with pytest.raises(InputError, match="cam_to_agent is not rigid"):
        predictor.predict(rgb, depth, intrinsics, stretched, instruction)
    with pytest.raises(InputError, match="depth must be a numpy array or a torch tensor"):
        predictor.predict(rgb, depth.tolist(), intrinsics, cam_to_agent, instruction)


def test_modes_are_peaks_after_suppression_by_hand() -> None:
    grid = BEVGrid(1.0, 0.25)  # G = 8; cell (i, j) centre (0.875 − 0.25 i, 0.875 − 0.25 j)
    probability = torch.zeros(8, 8)
    probability[1, 1], probability[1, 2], probability[6, 6], probability[4, 0] = 0.9, 0.8, 0.7, 0.3
    modes = heatmap_modes(probability, grid, k=3, radius_m=0.3)
    # (1, 2) lies 0.25 m from the first peak: suppressed; the next peaks are (6, 6) then (4, 0).
    assert [m[2] for m in modes] == pytest.approx([0.9, 0.7, 0.3])
    assert modes[1][:2] == pytest.approx((0.875 - 1.5, 0.875 - 1.5))
    assert heatmap_modes(probability, grid, k=3, radius_m=0.2)[1][2] == pytest.approx(0.8)


def test_the_documented_example_runs(module_and_data, tiny_dataset, tmp_path, repo_root) -> None:
    import sys

    module, _ = module_and_data
    checkpoint = tmp_path / "m.ckpt"
    torch.save({"hyper_parameters": dict(module.hparams), "state_dict": module.state_dict()}, checkpoint)
    script = repo_root / "experiments" / "predictor" / "example.py"
    assert script.name in (repo_root / "docs" / "predictor.md").read_text()
    result = processes.run(
        [sys.executable, str(script), str(checkpoint), str(tiny_dataset), str(tmp_path / "p.png"), "3"]
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "modes (x, y, p):" in result.stdout and (tmp_path / "p.png").is_file()

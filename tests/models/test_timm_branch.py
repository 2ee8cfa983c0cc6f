"""image_branch=timm: a beacon.pretrain encoder file round-trips into the branch, a file of another architecture is
refused, a frozen encoder stays frozen, and the lifted features have the contract's shape."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import save_file

from beacon.models.image_branch.timm import DenseTimmEncoder, TimmImageBranch

ARCH = "test_resnet.r160_in1k"  # timm's smallest ResNet: fast, same code path as resnet10t


def _saved(tmp_path, out_indices=(1, 2)):
    encoder = DenseTimmEncoder(ARCH, out_indices, channels=8)
    with torch.no_grad():
        for p in encoder.parameters():
            p.normal_()
    path = tmp_path / "model.safetensors"
    save_file({k: v.contiguous() for k, v in encoder.state_dict().items()}, path, metadata=encoder.metadata())
    return encoder, path


def _branch(weights, out_indices=(1, 2), **kw):
    return TimmImageBranch(1.6, 0.2, ARCH, weights=str(weights), out_indices=out_indices, encoder_channels=8, **kw)


def test_a_saved_encoder_loads_exactly(tmp_path) -> None:
    encoder, path = _saved(tmp_path)
    branch = _branch(path)
    for name, tensor in encoder.state_dict().items():
        assert torch.equal(branch.encoder.state_dict()[name], tensor), name
    assert encoder.stride == branch.encoder.stride == 4


def test_a_file_of_another_architecture_is_refused(tmp_path) -> None:
    _, path = _saved(tmp_path, out_indices=(1, 2))
    with pytest.raises(ValueError, match=r"holds another encoder.*out_indices"):
        _branch(path, out_indices=(1, 2, 3))
    with pytest.raises(FileNotFoundError, match="never downloaded"):
        _branch(tmp_path / "absent.safetensors")


def test_frozen_encoder_gets_no_gradient_and_stays_in_eval(tmp_path) -> None:
    _, path = _saved(tmp_path)
    branch = _branch(path, out_channels=5)
    branch.train()
    assert not branch.encoder.training and branch.project.training
    rgb, depth = torch.rand(1, 4, 3, 32, 32), torch.full((1, 4, 32, 32), 1.0)
    from beacon.geometry import rig

    intrinsics, cam_to_agent = rig(4, size=(32, 32))
    out = branch(rgb, depth, intrinsics[None], cam_to_agent[None])
    assert out.shape == (1, 5, 16, 16)
    out.sum().backward()
    assert all(p.grad is None for p in branch.encoder.parameters())
    assert branch.project.weight.grad is not None and branch.project.weight.grad.abs().sum() > 0


def test_no_weights_is_random_and_says_so() -> None:
    with pytest.warns(UserWarning, match="RANDOMLY INITIALISED"):
        TimmImageBranch(1.6, 0.2, ARCH, out_indices=(1, 2), encoder_channels=8)


def test_frozen_encoder_runs_channels_last_with_the_saved_encoders_features(tmp_path) -> None:
    """The frozen encoder is held channels-last (a faster forward on CPU); its features equal the saved encoder's run
    in the default layout, and a trained encoder keeps that layout."""
    encoder, path = _saved(tmp_path)
    frozen, trained = _branch(path), _branch(path, freeze=False)
    weight = next(p for p in frozen.encoder.parameters() if p.dim() == 4)
    assert weight.is_contiguous(memory_format=torch.channels_last) and not weight.is_contiguous()
    assert all(p.is_contiguous() for p in trained.encoder.parameters())
    rgb = torch.rand(8, 3, 32, 32)
    with torch.no_grad():
        expected = encoder.eval()(rgb)
        images = rgb.contiguous(memory_format=torch.channels_last)
        features = frozen.run_pretrained(frozen.encoder, images)
    scale = expected.abs().max().item()  # random weights: large activations, compared relative to their size
    torch.testing.assert_close(features, expected, rtol=1e-3, atol=1e-5 * scale)


def test_raw_colour_lifts_each_cells_colour_after_the_projected_channels(tmp_path) -> None:
    """Views of one colour: every cell the lifted points reach holds exactly that colour in the last three
    channels, and the projection makes the first ``out_channels - 3``."""
    from beacon.geometry import rig

    _, path = _saved(tmp_path)
    branch = _branch(path, out_channels=5, raw_colour=True)
    assert branch.project.out_channels == 2
    colour = torch.tensor([0.2, 0.4, 0.6])
    rgb = colour.view(1, 1, 3, 1, 1).expand(1, 4, 3, 32, 32).contiguous()
    intrinsics, cam_to_agent = rig(4, size=(32, 32))
    with torch.no_grad():
        out = branch.eval()(rgb, torch.full((1, 4, 32, 32), 1.0), intrinsics[None], cam_to_agent[None])
    assert out.shape == (1, 5, 16, 16)
    reached = out.abs().sum(1)[0] > 0
    assert reached.sum() > 8
    torch.testing.assert_close(out[0, 2:, reached], colour[:, None].expand(3, int(reached.sum())))
    with pytest.raises(ValueError, match="leaves the projection none"):
        _branch(path, out_channels=3, raw_colour=True)

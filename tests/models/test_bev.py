"""The BEV encoder's parts against hand-worked cases: lifting, the gates, SECOND's shapes, the composition."""

from __future__ import annotations

import math

import pytest
import torch
from hydra.utils import instantiate

from beacon.geometry import BEVGrid
from beacon.models.bev_encoder import BEVEncoder
from beacon.models.composed import build_model
from beacon.models.gate.identity import IdentityGate
from beacon.models.gate.learned import LearnedGate
from beacon.models.geometry_branch.none import OffGeometryBranch
from beacon.models.geometry_branch.second import SECONDGeometryBranch
from beacon.models.image_branch.dinov2_vits14 import DINOv2ImageBranch
from beacon.models.image_branch.lift import lift_to_bev
from beacon.models.image_branch.none import OffImageBranch
from beacon.models.image_branch.tiny_cnn import TinyCNNImageBranch
from beacon.models.off_branch import is_off
from tests.contracts.image_branch import synthetic_observation
from tests.test_contracts import compose_model

# The hand-worked cases: a grid of 1 m cells over [-4.5, 4.5) (G = 9) and one camera looking along +x from 1 m up.
HAND_GRID = BEVGrid(4.5, 1.0)


def front_camera(size: int, focal: float) -> tuple[torch.Tensor, torch.Tensor]:
    """intrinsics (1, 1, 3, 3) with a centred principal point and cam_to_agent (1, 1, 4, 4) of a camera at 1 m
    looking along agent +x: camera x (right) = agent −y, camera y (down) = agent −z, camera z = agent +x."""
    intrinsics = torch.tensor([[focal, 0.0, size / 2], [0.0, focal, size / 2], [0.0, 0.0, 1.0]])
    cam_to_agent = torch.tensor(
        [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
    )
    return intrinsics[None, None], cam_to_agent[None, None]


def expected_map(cells: dict[tuple[int, int], list[float]], channels: int) -> torch.Tensor:
    out = torch.zeros(1, channels, HAND_GRID.size, HAND_GRID.size)
    for (i, j), values in cells.items():
        out[0, :, i, j] = torch.tensor(values)
    return out


def test_lift_at_stride_1_puts_floor_features_under_their_pixels() -> None:
    # 4×4 image, f = 2: rows 2 and 3 see the floor at z-depth 1/0.25 = 4 and 1/0.75 = 4/3; rows 0-1 see the sky.
    # Row 2 lands at x = 4 (cell row 0), y = 3, 1, -1, -3 (columns 1, 3, 5, 7); row 3 at x = 4/3 (cell row 3),
    # y = 1, 1/3, -1/3, -1 (columns 3, 4, 4, 5). Channel 0 is constant 1.5, channel 1 the pixel's column u.
    intrinsics, cam_to_agent = front_camera(4, 2.0)
    depth = torch.tensor([0.0, 0.0, 4.0, 4.0 / 3.0])[:, None].expand(4, 4)[None, None]
    features = torch.stack([torch.full((4, 4), 1.5), torch.arange(4.0).expand(4, 4)])[None]
    bev = lift_to_bev(features, depth, intrinsics, cam_to_agent, HAND_GRID)
    expected = expected_map(
        {
            (0, 1): [1.5, 0],
            (0, 3): [1.5, 1],
            (0, 5): [1.5, 2],
            (0, 7): [1.5, 3],
            (3, 3): [1.5, 0],
            (3, 4): [1.5, 1.5],
            (3, 5): [1.5, 3],
        },
        2,
    )
    torch.testing.assert_close(bev, expected)
    assert bev[:, :, 5:].abs().sum() == 0, "cells behind the camera (x < 0) must stay empty"


def test_tiny_cnn_raw_colour_lifts_each_cells_mean_pixel_colour_after_the_learnt_channels() -> None:
    # The floor pixels of the first hand case (rows 2 and 3 of a 4 × 4 view, at stride 1): R = u / 4, G = row / 4,
    # B = 0.5, so cell (3, 4), which pixels u = 1 and 2 of row 3 reach, holds R = 1.5 / 4. (eval: a 4 × 4 view leaves
    # BatchNorm a 1 × 1 map.)
    intrinsics, cam_to_agent = front_camera(4, 2.0)
    depth = torch.tensor([0.0, 0.0, 4.0, 4.0 / 3.0])[:, None].expand(4, 4)[None, None]
    rows, columns = torch.meshgrid(torch.arange(4.0), torch.arange(4.0), indexing="ij")
    rgb = torch.stack([columns / 4, rows / 4, torch.full((4, 4), 0.5)])[None, None]
    branch = TinyCNNImageBranch(HAND_GRID.extent_m, HAND_GRID.cell_m, out_channels=5, feature_stride=1, raw_colour=True)
    assert branch.cnn[-1].out_channels == 2
    bev = branch.eval()(rgb, depth, intrinsics, cam_to_agent)
    assert bev.shape == (1, 5, HAND_GRID.size, HAND_GRID.size)
    cells = {(0, 1): 0.0, (0, 3): 0.25, (0, 5): 0.5, (0, 7): 0.75, (3, 3): 0.0, (3, 4): 0.375, (3, 5): 0.75}
    expected = expected_map({cell: [red, 0.5 + 0.25 * (cell[0] == 3), 0.5] for cell, red in cells.items()}, 3)
    torch.testing.assert_close(bev[:, 2:], expected)
    assert bev[:, :2].abs().sum() > 0, "the learnt channels come first and are the CNN's"
    with pytest.raises(ValueError, match="leaves the CNN none"):
        TinyCNNImageBranch(HAND_GRID.extent_m, HAND_GRID.cell_m, out_channels=3, raw_colour=True)


def test_lift_drops_points_outside_the_height_range() -> None:
    # Row 1 looks up (ray y = -0.25): pixel u = 0 at depth 1.6 is at height 1.4 (kept; x = 1.6, y = 1.2 -> cell
    # (2, 3)); pixel u = 3 at depth 2.4 is at height 1.6 (dropped with z_max 1.5).
    intrinsics, cam_to_agent = front_camera(4, 2.0)
    depth = torch.zeros(1, 1, 4, 4)
    depth[0, 0, 1, 0], depth[0, 0, 1, 3] = 1.6, 2.4
    bev = lift_to_bev(torch.ones(1, 1, 4, 4), depth, intrinsics, cam_to_agent, HAND_GRID, z_range=(-0.1, 1.5))
    torch.testing.assert_close(bev, expected_map({(2, 3): [1.0]}, 1))


def test_lift_at_stride_2_uses_the_block_centre_ray_and_its_nearest_depth() -> None:
    # 8×8 image, f = 4, a 4×4 feature map (stride 2). Feature row 2 covers image rows 4-5 (floor depths 8 and 8/3,
    # min 8/3) on the ray through image y = 5 (ray y 0.25): x = 8/3 (cell row 1), height 1/3, y = -ray_x · 8/3 =
    # 2, 2/3, -2/3, -2 for ray x = -3/4, -1/4, 1/4, 3/4 (columns 2, 3, 5, 6). Feature row 3 covers rows 6-7 (depths
    # 1.6 and 8/7, min 8/7) on ray y 0.75: x = 8/7 (cell row 3), y = 6/7, 2/7, -2/7, -6/7 (columns 3, 4, 4, 5).
    # Pixel (7, 0) is invalid, so block (3, 0) takes pixel (7, 1)'s 8/7; block (3, 3) has no valid depth: dropped.
    intrinsics, cam_to_agent = front_camera(8, 4.0)
    rows = (torch.arange(8.0) + 0.5 - 4.0) / 4.0
    depth = torch.where(rows > 0, 1.0 / rows.clamp_min(1e-6), torch.zeros(8))[:, None].repeat(1, 8)[None, None]
    depth[0, 0, 7, 0] = 0.0
    depth[0, 0, 6:, 6:] = 0.0
    bev = lift_to_bev(torch.full((1, 1, 4, 4), 2.0), depth, intrinsics, cam_to_agent, HAND_GRID)
    cells = [(1, 2), (1, 3), (1, 5), (1, 6), (3, 3), (3, 4)]
    torch.testing.assert_close(bev, expected_map({cell: [2.0] for cell in cells}, 1))


def test_lift_rejects_a_feature_map_that_does_not_tile_the_image() -> None:
    intrinsics, cam_to_agent = front_camera(8, 4.0)
    with pytest.raises(ValueError, match="whole-number stride"):
        lift_to_bev(torch.ones(1, 1, 3, 3), torch.ones(1, 1, 8, 8), intrinsics, cam_to_agent, HAND_GRID)


def test_learned_gate_matches_the_formula_with_fixed_weights() -> None:
    gate = LearnedGate(image_channels=1, geometry_channels=1, out_channels=1)
    with torch.no_grad():
        for parameter in gate.parameters():
            parameter.zero_()
        gate.gate_net[0].weight[0, 0, 1, 1] = 1.0  # hidden = relu(M)
        gate.gate_net[2].weight[0, 0, 1, 1] = 2.0  # G = σ(2·relu(M) − 1)
        gate.gate_net[2].bias.fill_(-1.0)
        gate.project.weight.copy_(torch.tensor([1.0, 10.0, 100.0]).view(1, 3, 1, 1))
        gate.project.bias.fill_(0.5)
    freespace = [[0.0, 0.5], [1.0, 0.25]]
    image = [[1.0, 2.0], [3.0, 4.0]]
    geometry = [[-1.0, 0.0], [2.0, 1.0]]
    expected = torch.zeros(1, 1, 2, 2)
    for i in range(2):
        for j in range(2):
            g = 1.0 / (1.0 + math.exp(-(2.0 * freespace[i][j] - 1.0)))
            expected[0, 0, i, j] = (1 - g) * image[i][j] + 10 * freespace[i][j] + 100 * g * geometry[i][j] + 0.5
    out = gate(torch.tensor(image)[None, None], torch.tensor(freespace)[None, None], torch.tensor(geometry)[None, None])
    torch.testing.assert_close(out, expected)


def test_learned_gate_starts_near_an_even_mix_and_needs_both_branches() -> None:
    gate = LearnedGate(image_channels=4, geometry_channels=3)
    g = gate.gate_map(torch.rand(2, 1, 16, 16))
    assert (g - 0.5).abs().max() < 0.05
    with pytest.raises(ValueError, match="gate=identity"):
        LearnedGate(image_channels=0, geometry_channels=3)
    with pytest.raises(ValueError, match="gate=identity"):
        gate(None, torch.rand(1, 1, 4, 4), torch.randn(1, 3, 4, 4))


@pytest.mark.parametrize(("image_channels", "geometry_channels"), [(0, 3), (3, 0)])
def test_identity_gate_with_one_branch_absent(image_channels: int, geometry_channels: int) -> None:
    gate = IdentityGate(image_channels, geometry_channels, out_channels=2)
    assert gate.project.in_channels == 4  # 3 channels of the present branch + M
    freespace_index = image_channels  # φ's inputs are [image, M, geometry] with the absent one left out
    with torch.no_grad():
        gate.project.weight.zero_()
        gate.project.bias.zero_()
        gate.project.weight[:, freespace_index] = 1.0
    freespace = torch.rand(2, 1, 5, 5)
    image = torch.randn(2, 3, 5, 5) if image_channels else None
    geometry = torch.randn(2, 3, 5, 5) if geometry_channels else None
    out = gate(image, freespace, geometry)
    torch.testing.assert_close(out, freespace.expand(2, 2, 5, 5))
    with pytest.raises(ValueError, match="channels=0 but given"):
        gate(torch.randn(2, 3, 5, 5), freespace, torch.randn(2, 3, 5, 5))


@pytest.mark.parametrize(("z_bins", "height"), [(8, 1), (16, 1), (32, 2), (41, 3)])
def test_second_keeps_the_grid_and_collapses_height(z_bins: int, height: int) -> None:
    # Four stride-2 height convs padded 1 (ceil halving): 32 -> 16 -> 8 -> 4 -> 2, 41 -> 21 -> 11 -> 6 -> 3.
    branch = SECONDGeometryBranch(1.6, 0.2, out_channels=5, z_bins=z_bins, base_channels=2)
    encoded = branch.encoder(torch.zeros(1, 3, z_bins, 16, 16))
    assert encoded.shape == (1, 16, height, 16, 16)  # 8·base channels, in-plane 16×16 kept
    assert branch.collapse.in_channels == 16 * height
    _, depth, intrinsics, cam_to_agent = synthetic_observation()
    assert branch(depth, intrinsics, cam_to_agent).shape == (2, 5, 16, 16)


def test_second_runs_in_float32_under_a_cpu_autocast_with_the_same_output_and_gradients() -> None:
    torch.manual_seed(0)
    branch = SECONDGeometryBranch(1.6, 0.2, out_channels=5, z_bins=8, base_channels=2)
    _, depth, intrinsics, cam_to_agent = synthetic_observation()
    outputs = []
    for autocast in (False, True):
        branch.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
            out = branch(depth, intrinsics, cam_to_agent)
        out.square().sum().backward()
        outputs.append((out, [p.grad.clone() for p in branch.parameters()]))
    (plain, plain_grads), (cast, cast_grads) = outputs
    assert cast.dtype == torch.float32
    torch.testing.assert_close(cast, plain, rtol=0, atol=0)
    for a, b in zip(cast_grads, plain_grads, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_second_voxel_features_of_one_point() -> None:
    # Pixel (2, 1) at depth 4 is the floor point (4, 1, 0): cell (0, 3); height bins of 0.15 m from -0.1, so bin 0
    # with the point 0.1 / 0.15 = 2/3 of the way up.
    branch = SECONDGeometryBranch(HAND_GRID.extent_m, HAND_GRID.cell_m, z_bins=16, base_channels=2)
    intrinsics, cam_to_agent = front_camera(4, 2.0)
    depth = torch.zeros(1, 1, 4, 4)
    depth[0, 0, 2, 1] = 4.0
    volume = branch.voxel_features(depth, intrinsics, cam_to_agent)
    expected = torch.zeros(1, 3, 16, 9, 9)
    expected[0, :, 0, 0, 3] = torch.tensor([1.0, math.log(2.0), 2.0 / 3.0])
    torch.testing.assert_close(volume, expected)


GRID = BEVGrid(3.2, 0.2)  # G = 32


def tiny_cnn() -> TinyCNNImageBranch:
    return TinyCNNImageBranch(GRID.extent_m, GRID.cell_m, out_channels=6)


def second() -> SECONDGeometryBranch:
    return SECONDGeometryBranch(GRID.extent_m, GRID.cell_m, out_channels=5, z_bins=8, base_channels=2)


@pytest.mark.parametrize(
    ("image", "geometry", "gate", "gate_inputs"),
    [
        (tiny_cnn, second, LearnedGate, 6 + 1 + 5),
        (tiny_cnn, OffGeometryBranch, IdentityGate, 6 + 1),
        (OffImageBranch, second, IdentityGate, 1 + 5),
    ],
    ids=["tiny_cnn-second-learned", "tiny_cnn-none-identity", "none-second-identity"],
)
def test_encoder_end_to_end(image, geometry, gate, gate_inputs: int) -> None:
    image_branch, geometry_branch = image(), geometry()
    gate_module = gate(image_branch.out_channels, geometry_branch.out_channels, out_channels=7)
    assert gate_module.project.in_channels == gate_inputs
    encoder = BEVEncoder(image_branch, geometry_branch, gate_module, GRID.extent_m, GRID.cell_m)
    assert encoder.out_channels == 7
    rgb, depth, intrinsics, cam_to_agent = synthetic_observation()
    bev = encoder(rgb, depth, intrinsics, cam_to_agent)
    assert bev.shape == (2, 7, 32, 32) and torch.isfinite(bev).all()
    bev.square().mean().backward()
    assert all(p.grad is not None for p in encoder.parameters())


def test_encoder_refuses_both_branches_off_and_a_mismatched_gate() -> None:
    with pytest.raises(ValueError, match="both BEV branches are off"):
        BEVEncoder(OffImageBranch(), OffGeometryBranch(), IdentityGate(0, 0), GRID.extent_m, GRID.cell_m)
    with pytest.raises(ValueError, match="expects 4 image channels but the image branch gives 6"):
        BEVEncoder(tiny_cnn(), second(), LearnedGate(4, 5), GRID.extent_m, GRID.cell_m)
    with pytest.raises(ValueError, match="built on"):
        BEVEncoder(tiny_cnn(), second(), LearnedGate(6, 5), 1.6, 0.2)


def test_off_branches() -> None:
    for off in (OffImageBranch, OffGeometryBranch):
        assert is_off(off) and is_off(off()) and off().out_channels == 0
        with pytest.raises(RuntimeError, match="is off"):
            off()(torch.zeros(1))
    assert not is_off(tiny_cnn()) and not is_off(SECONDGeometryBranch)


def test_gate_channels_follow_the_composed_branches() -> None:
    """The builder fills the gate's channel counts from the branches it built (the YAML does not set them)."""
    for choice, expected in (
        ({"image_branch": "tiny_cnn", "geometry_branch": "none", "gate": "identity"}, (32, 0)),
        ({"image_branch": "tiny_cnn", "geometry_branch": "second", "gate": "learned"}, (32, 64)),
        ({"image_branch": "none", "geometry_branch": "second", "gate": "identity"}, (0, 64)),
    ):
        cfg = compose_model(choice)
        assert "image_channels" not in cfg.model.gate
        gate = build_model(cfg.model, BEVGrid(6.4, 0.2)).bev_encoder.gate
        assert (gate.image_channels, gate.geometry_channels) == expected
    assert instantiate(cfg.model.geometry_branch).grid == BEVGrid(6.4, 0.2)


def test_dinov2_loads_local_weights_and_stays_frozen(tmp_path) -> None:
    import timm
    from safetensors.torch import save_file

    source = timm.create_model("vit_small_patch14_dinov2", pretrained=False, num_classes=0)  # 518², 37×37 patches
    path = tmp_path / "dinov2_vits14.safetensors"
    save_file({k: v.contiguous() for k, v in source.state_dict().items()}, str(path))
    branch = DINOv2ImageBranch(1.6, 0.2, image_size=56, weights_path=str(path))
    torch.testing.assert_close(branch.backbone.blocks[3].mlp.fc1.weight, source.blocks[3].mlp.fc1.weight)
    assert branch.backbone.pos_embed.shape == (1, 1 + 4 * 4, 384)  # resampled to the 4×4 patches of 56²
    branch.train()
    assert not branch.backbone.training and branch.project.training
    assert not any(p.requires_grad for p in branch.backbone.parameters())
    with pytest.warns(UserWarning, match="RANDOMLY INITIALISED"):
        DINOv2ImageBranch(1.6, 0.2, image_size=56)
    with pytest.raises(FileNotFoundError, match="never downloaded"):
        DINOv2ImageBranch(1.6, 0.2, image_size=56, weights_path=str(tmp_path / "missing.pt"))

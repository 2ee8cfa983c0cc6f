"""fusion=convfuser_second: the paper's decoder with BEVFusion's SECOND + SECONDFPN between the fuser and the head."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from beacon.models.fusion.convfuser import ConvFuserDecoder
from beacon.models.fusion.convfuser_second import SECONDFPN, ConvFuserSECONDDecoder


def test_each_stage_is_a_strided_conv_then_its_layers_and_every_branch_returns_at_input_resolution() -> None:
    fpn = SECONDFPN(6, out_channels=[4, 8], layer_nums=[2, 3], strides=[1, 2], upsample_channels=[5, 7])
    for stage, (stride, layers) in zip(fpn.stages, [(1, 2), (2, 3)], strict=True):
        convs = [m for m in stage if isinstance(m, nn.Conv2d)]
        assert len(convs) == 1 + layers
        assert [c.stride for c in convs] == [(stride, stride)] + [(1, 1)] * layers
        assert all(c.bias is None for c in convs)
        assert all(m.eps == 1e-3 and m.momentum == 0.01 for m in stage if isinstance(m, nn.BatchNorm2d))
    # the second stage runs at 1/2: its transposed conv has kernel = stride = 2
    assert [u[0].stride for u in fpn.upsamples] == [(1, 1), (2, 2)]
    assert fpn.out_channels == 12
    assert fpn(torch.randn(2, 6, 8, 8)).shape == (2, 12, 8, 8)


def test_the_stride_two_branch_sees_one_coarse_cell_per_two_by_two_block() -> None:
    """Transposed conv with kernel = stride: each fine cell depends on exactly one coarse cell, so a change of one
    coarse cell changes exactly its 2×2 block (the branch's own transposed conv, a hand-placed map)."""
    fpn = SECONDFPN(3, out_channels=[4, 4], layer_nums=[1, 1], strides=[1, 2], upsample_channels=[2, 2]).eval()
    coarse = torch.zeros(1, 4, 4, 4)
    coarse[0, :, 1, 2] = torch.tensor([1.0, -2.0, 0.5, 3.0])
    upsample = fpn.upsamples[1][0]
    with torch.no_grad():
        changed = (upsample(coarse) - upsample(torch.zeros_like(coarse))).abs().sum(1)[0] > 0
    expected = torch.zeros(8, 8, dtype=torch.bool)
    expected[2:4, 4:6] = True
    assert torch.equal(changed, expected)


def test_bad_stage_lists_and_an_indivisible_grid_are_refused() -> None:
    with pytest.raises(ValueError, match="one entry per stage"):
        SECONDFPN(4, out_channels=[4, 8], layer_nums=[1], strides=[1, 2], upsample_channels=[4, 4])
    with pytest.raises(ValueError, match="grid size 18 must divide by the backbone's stride 4"):
        ConvFuserSECONDDecoder(8, 16, 18, [8, 16], [1, 1], [2, 2], [8, 8], fused_channels=12)


def test_the_decoder_puts_the_backbone_between_fuser_and_head_and_convfuser_keeps_its_state_dict() -> None:
    decoder = ConvFuserSECONDDecoder(8, 16, 16, [8, 16], [1, 1], [1, 2], [8, 8], fused_channels=12)
    assert decoder.backbone.out_channels == 16 and decoder.decoder[0][0].in_channels == 16
    bev, nav = torch.randn(2, 8, 16, 16), torch.randn(2, 16)
    assert decoder(bev, nav, torch.zeros(2, 1, 16), torch.ones(2, 1, dtype=torch.bool)).shape == (2, 16, 16)
    # fusion=convfuser has no backbone parameters, so checkpoints written before the backbone existed still load
    plain = ConvFuserDecoder(8, 16, 16)
    assert not any(k.startswith("backbone.") for k in plain.state_dict())
    assert any(k.startswith("backbone.") for k in decoder.state_dict())

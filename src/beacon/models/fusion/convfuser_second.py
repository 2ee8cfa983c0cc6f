"""The paper's decoder with BEVFusion's BEV backbone: ConvFuser, mmdet3d's 2D ``SECOND`` + ``SECONDFPN``, the head.

SECOND (mmdet3d ``backbones/second.py``): stages, each a 3×3 conv with the stage's stride then ``layer_num`` 3×3
convs, every conv without bias and followed by BN (eps 1e-3, momentum 0.01) and ReLU. SECONDFPN
(``necks/second_fpn.py``): each stage's output brought back to the input resolution by a transposed conv with
kernel = stride = the stage's total stride (a 1×1 one for stride 1), BN, ReLU; the results concatenated on
channels. BEVFusion's BEV map segmentation uses strides (1, 2), five layers per stage, 128 / 256 channels and
256 + 256 upsampled channels; the tiny preset scales the widths down (conf/model/fusion/convfuser_second.yaml).
"""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.fusion.convfuser import ConvFuserDecoder
from beacon.registry import register


def _bn_relu(channels: int) -> list[nn.Module]:
    return [nn.BatchNorm2d(channels, eps=1e-3, momentum=0.01), nn.ReLU(inplace=True)]


class SECONDFPN(nn.Module):
    """x (B, in_channels, G, G) -> (B, sum(upsample_channels), G, G); G must divide by the product of ``strides``
    (:class:`ConvFuserSECONDDecoder` refuses a grid that does not when it is built)."""

    def __init__(
        self,
        in_channels: int,
        out_channels: list[int],
        layer_nums: list[int],
        strides: list[int],
        upsample_channels: list[int],
    ) -> None:
        super().__init__()
        if not len(out_channels) == len(layer_nums) == len(strides) == len(upsample_channels) >= 1:
            raise ValueError(
                "out_channels, layer_nums, strides and upsample_channels need one entry per stage, got "
                f"{list(out_channels)}, {list(layer_nums)}, {list(strides)}, {list(upsample_channels)}"
            )
        self.stages, self.upsamples = nn.ModuleList(), nn.ModuleList()
        cin, total_stride = in_channels, 1
        for cout, layers, stride, up in zip(out_channels, layer_nums, strides, upsample_channels, strict=True):
            block = [nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False), *_bn_relu(cout)]
            for _ in range(layers):
                block += [nn.Conv2d(cout, cout, 3, padding=1, bias=False), *_bn_relu(cout)]
            self.stages.append(nn.Sequential(*block))
            total_stride *= stride
            self.upsamples.append(
                nn.Sequential(
                    nn.ConvTranspose2d(cout, up, total_stride, stride=total_stride, bias=False), *_bn_relu(up)
                )
            )
            cin = cout
        self.total_stride = total_stride
        self.out_channels = sum(upsample_channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        outputs = []
        for stage, upsample in zip(self.stages, self.upsamples, strict=True):
            x = stage(x)
            outputs.append(upsample(x))
        return torch.cat(outputs, dim=1)


@register("fusion", "convfuser_second")
class ConvFuserSECONDDecoder(ConvFuserDecoder):
    """:class:`ConvFuserDecoder` with a :class:`SECONDFPN` between the fuser and the head (its stage lists are
    SECONDFPN's). bev (B, C, G, G), nav (B, D) -> (B, G, G)."""

    def __init__(
        self,
        bev_channels: int,
        nav_dim: int,
        grid_size: int,
        out_channels: list[int],
        layer_nums: list[int],
        strides: list[int],
        upsample_channels: list[int],
        nav_channels: int = 32,
        fused_channels: int = 64,
        start_size: int = 8,
        normalize_bev: bool = False,
    ) -> None:
        backbone = SECONDFPN(fused_channels, out_channels, layer_nums, strides, upsample_channels)
        if grid_size % backbone.total_stride:
            raise ValueError(
                f"the BEV grid size {grid_size} must divide by the backbone's stride {backbone.total_stride}"
            )
        super().__init__(
            bev_channels,
            nav_dim,
            grid_size,
            nav_channels,
            fused_channels,
            start_size,
            backbone,
            normalize_bev=normalize_bev,
        )

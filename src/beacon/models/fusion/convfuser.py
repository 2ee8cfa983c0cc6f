"""The paper's post-fusion decoder: NAV→BEV projection, BEVFusion's ConvFuser, then convolutions to logits."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.fusion.nav_to_bev import NavToBEV
from beacon.registry import register


def conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU())


@register("fusion", "convfuser")
class ConvFuserDecoder(nn.Module):
    """logits = Conv1×1(Conv3×3-BN-ReLU×2(backbone(ConvFuser([F_BEV, NavToBEV(F_NAV)])))).

    ConvFuser (mit-han-lab/bevfusion ``fusers/conv.py``): concatenate on channels → Conv2d 3×3 without bias → BN →
    ReLU. ``backbone`` (B, fused_channels, G, G) -> (B, backbone.out_channels, G, G) runs between the fuser and the
    head: none in ``fusion=convfuser``, BEVFusion's SECOND + SECONDFPN in ``fusion=convfuser_second``.
    The head after it is BEVFusion's segmentation head shape. bev (B, C, G, G), nav (B, D) -> (B, G, G).
    """

    def __init__(
        self,
        bev_channels: int,
        nav_dim: int,
        grid_size: int,
        nav_channels: int = 32,
        fused_channels: int = 64,
        start_size: int = 8,
        backbone: nn.Module | None = None,
    ) -> None:
        super().__init__()
        self.nav_to_bev = NavToBEV(nav_dim, grid_size, nav_channels, start_size)
        self.fuser = conv_bn_relu(bev_channels + nav_channels, fused_channels)
        self.backbone = nn.Identity() if backbone is None else backbone
        width = fused_channels if backbone is None else backbone.out_channels
        self.decoder = nn.Sequential(conv_bn_relu(width, width), conv_bn_relu(width, width), nn.Conv2d(width, 1, 1))

    def forward(
        self, bev: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> torch.Tensor:
        fused = self.fuser(torch.cat([bev, self.nav_to_bev(nav)], dim=1))
        return self.decoder(self.backbone(fused))[:, 0]

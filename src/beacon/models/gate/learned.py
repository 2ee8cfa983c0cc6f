"""The paper's free-space gate: G = σ(conv(M)), F_BEV = φ([(1−G)⊙F_img, M, G⊙F_geom]) with φ a 1×1 conv."""

from __future__ import annotations

import torch
from torch import nn

from beacon.registry import register

#: Width of the small conv stack that predicts the gate from M.
HIDDEN_CHANNELS = 8


@register("gate", "learned")
class LearnedGate(nn.Module):
    """image (B, Ci, G, G), freespace M (B, 1, G, G), geometry (B, Cg, G, G) -> (B, out_channels, G, G).

    The gate is 3×3 conv 1→8, ReLU, 3×3 conv 8→1, sigmoid: one value per cell shared by all channels, G → 1 trusts
    the depth geometry and G → 0 the image features. The last conv starts at 1/100 of its default weights and zero
    bias, so G starts within about 0.02 of 0.5 (an even mix) while every parameter still gets a gradient.
    Needs both branches: with one off, use the identity gate (the img_only / geom_only ablations).
    """

    def __init__(self, image_channels: int, geometry_channels: int, out_channels: int = 64) -> None:
        super().__init__()
        if image_channels <= 0 or geometry_channels <= 0:
            raise ValueError(
                f"the learned gate mixes the image and the geometry branch and needs both, got image_channels="
                f"{image_channels}, geometry_channels={geometry_channels}; with a branch off use model/gate=identity "
                "(as the img_only / geom_only ablations do)"
            )
        self.image_channels = image_channels
        self.geometry_channels = geometry_channels
        self.out_channels = out_channels
        self.gate_net = nn.Sequential(
            nn.Conv2d(1, HIDDEN_CHANNELS, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(HIDDEN_CHANNELS, 1, 3, padding=1),
        )
        last = self.gate_net[-1]
        with torch.no_grad():
            last.weight.mul_(0.01)
            last.bias.zero_()
        self.project = nn.Conv2d(image_channels + 1 + geometry_channels, out_channels, 1)

    def gate_map(self, freespace: torch.Tensor) -> torch.Tensor:
        """G (B, 1, G, G) in [0, 1] from M (B, 1, G, G)."""
        return torch.sigmoid(self.gate_net(freespace))

    def forward(
        self, image: torch.Tensor | None, freespace: torch.Tensor, geometry: torch.Tensor | None
    ) -> torch.Tensor:
        if image is None or geometry is None:
            raise ValueError(
                "the learned gate needs both the image and the geometry features; with a branch off "
                "use model/gate=identity (the img_only / geom_only ablations)"
            )
        gate = self.gate_map(freespace)
        return self.project(torch.cat([(1 - gate) * image, freespace, gate * geometry], dim=1))

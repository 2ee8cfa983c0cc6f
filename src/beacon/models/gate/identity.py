"""No gating: F_BEV = φ([F_img, M, F_geom]) over the sources that are present (the no_gate, img_only and geom_only
ablations); φ is a 1×1 conv."""

from __future__ import annotations

import torch
from torch import nn

from beacon.registry import register


@register("gate", "identity")
class IdentityGate(nn.Module):
    """image (B, Ci, G, G) or None, freespace M (B, 1, G, G), geometry (B, Cg, G, G) or None -> (B, out, G, G).

    ``image_channels`` / ``geometry_channels`` 0 mean that branch is off and must be passed as None; φ then sees
    Ci + 1 + Cg input channels in the order image, M, geometry.
    """

    def __init__(self, image_channels: int, geometry_channels: int, out_channels: int = 64) -> None:
        super().__init__()
        if image_channels < 0 or geometry_channels < 0:
            raise ValueError(f"channel counts must be >= 0 (0 = off), got {image_channels}, {geometry_channels}")
        self.image_channels = image_channels
        self.geometry_channels = geometry_channels
        self.out_channels = out_channels
        self.project = nn.Conv2d(image_channels + 1 + geometry_channels, out_channels, 1)

    def forward(
        self, image: torch.Tensor | None, freespace: torch.Tensor, geometry: torch.Tensor | None
    ) -> torch.Tensor:
        for name, features, channels in (
            ("image", image, self.image_channels),
            ("geometry", geometry, self.geometry_channels),
        ):
            if (features is None) != (channels == 0):
                given = "None" if features is None else f"{features.shape[1]} channels"
                raise ValueError(f"identity gate built with {name}_channels={channels} but given {name} {given}")
        present = [t for t in (image, freespace, geometry) if t is not None]
        return self.project(torch.cat(present, dim=1))

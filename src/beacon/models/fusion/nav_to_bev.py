"""The NAV→BEV projection: F_NAV to a BEV-aligned feature map by a linear map and convolutional upsampling."""

from __future__ import annotations

import math

import torch
from torch import nn


class NavToBEV(nn.Module):
    """nav (B, D) -> (B, channels, G, G): Linear to channels × s × s (s = start_size), then ×2 upsampling steps
    (bilinear + 3×3 conv + BN + ReLU) until G; G / start_size must be a power of two."""

    def __init__(self, nav_dim: int, grid_size: int, channels: int = 32, start_size: int = 8) -> None:
        super().__init__()
        steps = math.log2(grid_size / start_size)
        if steps < 0 or steps != int(steps):
            raise ValueError(f"grid size {grid_size} must be start_size {start_size} times a power of two")
        self.channels, self.start_size = channels, start_size
        self.linear = nn.Linear(nav_dim, channels * start_size * start_size)
        self.up = nn.Sequential(
            *[
                nn.Sequential(
                    nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False),
                    nn.Conv2d(channels, channels, 3, padding=1, bias=False),
                    nn.BatchNorm2d(channels),
                    nn.ReLU(),
                )
                for _ in range(int(steps))
            ]
        )

    def forward(self, nav: torch.Tensor) -> torch.Tensor:
        start = self.linear(nav).view(nav.shape[0], self.channels, self.start_size, self.start_size)
        return self.up(start)

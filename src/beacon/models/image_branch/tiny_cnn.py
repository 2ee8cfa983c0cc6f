"""The tiny preset's image branch: a three-layer strided CNN per view, lifted to BEV with depth."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.image_branch.lift import RGB_CHANNELS, lift_to_bev, with_raw_colour
from beacon.registry import register

#: The CNN's own output stride (two stride-2 convolutions).
CNN_STRIDE = 4


@register("image_branch", "tiny_cnn")
class TinyCNNImageBranch(nn.Module):
    """conv 3→16 (stride 2) → conv 16→32 (stride 2) → conv 32→C, BN + ReLU between, on every view.

    The map is resampled bilinearly to stride ``feature_stride`` when that differs from the CNN's stride 4, then
    lifted with :func:`~beacon.models.image_branch.lift.lift_to_bev`. rgb (B, V, 3, H, W) in [0, 1],
    depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4) -> (B, out_channels, G, G); H and W
    must be multiples of ``feature_stride``. With ``raw_colour`` the last three of the ``out_channels`` are not
    learnt: the views' mean R, G, B over each ``feature_stride`` block, lifted beside the CNN's
    ``out_channels - 3`` (beyond the paper: F_BEV then holds each cell's colour from the first step;
    experiments/grounding/).
    """

    def __init__(
        self,
        grid_extent_m: float,
        grid_cell_m: float,
        out_channels: int = 32,
        feature_stride: int = 4,
        z_min: float = -0.1,
        z_max: float = 2.0,
        scatter_backend: str = "torch",
        raw_colour: bool = False,
    ) -> None:
        super().__init__()
        if feature_stride < 1 or not z_max > z_min:
            raise ValueError(f"need feature_stride >= 1 and z_max > z_min, got {feature_stride}, {z_min}, {z_max}")
        learnt_channels = out_channels - RGB_CHANNELS if raw_colour else out_channels
        if learnt_channels < 1:
            raise ValueError(
                f"raw_colour takes {RGB_CHANNELS} of out_channels and leaves the CNN none: out_channels={out_channels}"
            )
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.out_channels = out_channels
        self.feature_stride = feature_stride
        self.z_range = (z_min, z_max)
        self.scatter_backend = scatter_backend
        self.raw_colour = raw_colour
        self.cnn = nn.Sequential(
            nn.Conv2d(3, 16, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(16),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 32, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(32),
            nn.ReLU(inplace=True),
            nn.Conv2d(32, learnt_channels, 3, padding=1),
        )

    def forward(
        self, rgb: torch.Tensor, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
    ) -> torch.Tensor:
        height, width = rgb.shape[-2:]
        stride = self.feature_stride
        if height % stride or width % stride:
            raise ValueError(f"image size {height}×{width} must be a multiple of feature_stride {stride}")
        views = rgb.flatten(0, 1)
        features = self.cnn(views)
        size = (height // stride, width // stride)
        if features.shape[-2:] != size:
            features = F.interpolate(features, size=size, mode="bilinear", align_corners=False)
        if self.raw_colour:
            features = with_raw_colour(features, views)
        return lift_to_bev(features, depth, intrinsics, cam_to_agent, self.grid, self.z_range, self.scatter_backend)

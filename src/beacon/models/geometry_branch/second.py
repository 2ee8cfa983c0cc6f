"""The geometry branch: voxelised depth points through a dense SECOND-style 3D encoder, height collapsed.

Voxel features (3 channels per voxel of the grid's cells × ``z_bins`` height bins over [z_min, z_max)):
occupancy (1 where a point falls), log(1 + point count), and the mean height of its points inside the voxel as a
fraction of the bin, in [0, 1).

The encoder follows OpenPCDet's ``VoxelBackBone8x`` with every sparse convolution made dense (SubMConv3d → Conv3d
kernel 3 padding 1, SparseConv3d → Conv3d), channels as multiples of ``base_channels`` b (b = 16 in SECOND):
input conv 3→b, conv1 b→b, three stages b→2b→4b→4b (a strided conv, then two kernel-3 convs), an output conv
4b→8b with kernel (3, 1, 1) and stride (2, 1, 1); BN (eps 1e-3, momentum 0.01) and ReLU after every conv.
HeightCompression then reshapes (B, 8b, D, G, G) to (B, 8b·D, G, G) and a 1×1 conv maps it to ``out_channels``.

Deviations from OpenPCDet, all because BEACON predicts on the full G×G grid while SECOND detects at 1/8 of its
input resolution:
- every strided conv strides in height only, (2, 1, 1), so the in-plane G×G resolution is kept;
- the strided convs all pad 1 in height (OpenPCDet's third one pads (0, 1, 1)) and the output conv pads (1, 0, 0)
  (OpenPCDet: 0); with its 41 height bins OpenPCDet can afford unpadded height, our 8–16 bins cannot. Each of the
  four height strides maps D to ceil(D / 2), so D = ceil(z_bins / 16) (1 for 8 or 16 bins, 2 for 32).
The 3D volumes run in ``channels_last_3d`` memory format, several times faster for Conv3d on CPU (oneDNN).
"""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid, unproject_depth, voxelize
from beacon.registry import register

#: Voxel feature channels: occupancy, log(1 + count), mean height within the bin.
VOXEL_CHANNELS = 3


def conv_bn_relu(
    in_channels: int,
    out_channels: int,
    kernel: int | tuple[int, int, int] = 3,
    stride: int | tuple[int, int, int] = 1,
    padding: int | tuple[int, int, int] = 1,
) -> list[nn.Module]:
    """Conv3d (no bias) + BN (SECOND's eps 1e-3, momentum 0.01) + ReLU."""
    return [
        nn.Conv3d(in_channels, out_channels, kernel, stride=stride, padding=padding, bias=False),
        nn.BatchNorm3d(out_channels, eps=1e-3, momentum=0.01),
        nn.ReLU(inplace=True),
    ]


def encoded_height(z_bins: int) -> int:
    """Height D after the encoder's four stride-2 height convolutions (each padded 1): ceil halving, four times."""
    height = z_bins
    for _ in range(4):
        height = (height + 1) // 2
    return height


@register("geometry_branch", "second")
class SECONDGeometryBranch(nn.Module):
    """depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4) -> (B, out_channels, G, G)."""

    def __init__(
        self,
        grid_extent_m: float,
        grid_cell_m: float,
        out_channels: int = 64,
        z_min: float = -0.1,
        z_max: float = 2.3,
        z_bins: int = 16,
        base_channels: int = 16,
        scatter_backend: str = "torch",
    ) -> None:
        super().__init__()
        if not z_max > z_min or z_bins < 1 or base_channels < 1:
            raise ValueError(
                f"need z_max > z_min, z_bins >= 1, base_channels >= 1; got {z_min}, {z_max}, {z_bins}, {base_channels}"
            )
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.out_channels = out_channels
        self.z_min, self.z_max, self.z_bins = z_min, z_max, z_bins
        self.scatter_backend = scatter_backend
        b = base_channels
        layers = conv_bn_relu(VOXEL_CHANNELS, b) + conv_bn_relu(b, b)  # conv_input, conv1
        for stage_in, stage_out in ((b, 2 * b), (2 * b, 4 * b), (4 * b, 4 * b)):  # conv2, conv3, conv4
            layers += conv_bn_relu(stage_in, stage_out, stride=(2, 1, 1))
            layers += conv_bn_relu(stage_out, stage_out) + conv_bn_relu(stage_out, stage_out)
        layers += conv_bn_relu(4 * b, 8 * b, kernel=(3, 1, 1), stride=(2, 1, 1), padding=(1, 0, 0))  # conv_out
        self.encoder = nn.Sequential(*layers)
        self.collapse = nn.Conv2d(8 * b * encoded_height(z_bins), out_channels, 1)

    def voxel_features(self, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor) -> torch.Tensor:
        """The encoder's input (B, 3, z_bins, G, G) from the valid depth pixels of every view."""
        batch = depth.shape[0]
        depth = torch.nan_to_num(depth.float(), nan=0.0, posinf=0.0, neginf=0.0)
        valid = depth > 0
        points = unproject_depth(depth, intrinsics, cam_to_agent)[valid]  # (N, 3)
        batch_index = torch.arange(batch, device=depth.device).view(-1, 1, 1, 1).expand(valid.shape)[valid]
        bin_position = (points[:, 2] - self.z_min) / (self.z_max - self.z_min) * self.z_bins
        within_bin = bin_position - torch.floor(bin_position)
        voxels = voxelize(
            points,
            self.grid,
            self.z_min,
            self.z_max,
            self.z_bins,
            within_bin[:, None],
            batch_index,
            batch,
            self.scatter_backend,
        )
        return torch.cat([voxels.occupancy(), torch.log1p(voxels.point_count()), voxels.mean_features()], dim=1)

    def forward(self, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            volume = self.voxel_features(depth, intrinsics, cam_to_agent)
        # float32 under a CPU autocast: torch 2.14.1's oneDNN bf16 backward through this stack of 3D convolutions
        # returned, now and then, gradients of 1e19 and more (docs/benchmarks.md); CUDA autocast is unaffected.
        with torch.autocast("cpu", enabled=False):
            encoded = self.encoder(volume.contiguous(memory_format=torch.channels_last_3d))  # (B, 8b, D, G, G)
            batch, channels, height, size, _ = encoded.shape
            return self.collapse(encoded.reshape(batch, channels * height, size, size))

"""The paper's post-fusion decoder: NAV→BEV projection, BEVFusion's ConvFuser, then convolutions to logits."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.fusion.cell_coordinates import cell_centres, coordinate_channels
from beacon.models.fusion.nav_to_bev import NavToBEV
from beacon.models.fusion.referent_namer import ReferentNamer
from beacon.models.kinds import FusionOutput, Referent
from beacon.registry import register


def conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU())


@register("fusion", "convfuser")
class ConvFuserDecoder(nn.Module):
    """logits = Conv1×1(Conv3×3-BN-ReLU×2(backbone(ConvFuser([norm(F_BEV), NavToBEV(F_NAV)])))), norm the identity
    unless ``normalize_bev``.

    ConvFuser (mit-han-lab/bevfusion ``fusers/conv.py``): concatenate on channels → Conv2d 3×3 without bias → BN →
    ReLU. ``backbone`` (B, fused_channels, G, G) -> (B, backbone.out_channels, G, G) runs between the fuser and the
    head: none in ``fusion=convfuser``, BEVFusion's SECOND + SECONDFPN in ``fusion=convfuser_second``.
    The head after it is BEVFusion's segmentation head shape. bev (B, C, G, G), nav (B, D) -> (B, G, G).

    ``work_stride`` s > 1 runs the fuser, the backbone and the head on a grid s times coarser (G / s cells a side):
    F_BEV average-pooled over s × s blocks, [NAV] projected to that grid, and the logits bilinearly upsampled back
    to G × G (``align_corners=False``: each coarse value sits at its block's centre) — BEVFusion's segmentation head
    likewise resamples its BEV input to the grid it decodes on (``BEVGridTransform``). The per-instruction
    convolutions then cost about 1 / s² as much. s = 1 (the default) is the paper's decoder at the label grid.

    ``normalize_bev`` puts a BatchNorm on F_BEV before the concatenation, so that both inputs reach the fuser at
    unit scale, as BEVFusion's camera and LiDAR BEV maps do (each leaves a Conv-BN-ReLU block); the NAV map leaves
    :class:`NavToBEV`'s BN-ReLU.

    ``coordinates`` (beyond the paper) adds the working cells' coordinate channels (x, y, r / extent, cos θ, sin θ,
    :func:`~beacon.models.fusion.cell_coordinates.coordinate_channels`) to the concatenation, so that the
    convolutions know where each cell lies from the agent — the landmark relations are taken from the agent's view.

    With ``nav_guess`` (beyond the paper, a training aid that leaves the forward map as it is): a linear map of the
    LayerNormed [NAV] state to one logit per cell of a ``guess_size`` grid and a softmax over them, returned as
    :class:`FusionOutput`'s ``guess`` for ``loss.guess_weight`` to supervise with the target, so that [NAV] gets a
    direct gradient toward where the target is. The logits do not read it (the paper's decoder is unchanged), so
    with ``guess_weight`` 0 the extra map only costs its linear layer. It needs ``grid_extent_m`` and
    ``grid_cell_m`` (the model builder fills them in).

    With ``fused_referent`` (beyond the paper, a training aid of the same kind): a 1 × 1 convolution of the fused
    features to one logit per working cell and a softmax over them, returned as :class:`FusionOutput`'s
    ``referent`` (one slot) for ``loss.referent_weight`` to pull toward the first named object, so that the fuser
    itself learns to mark the cells that hold what the instruction names. The logits do not read it either.

    With ``name_referent`` (beyond the paper, a training aid of the same kind): linear maps of the LayerNormed [NAV]
    state to the catalogue's categories and colours (and none), returned as :class:`FusionOutput`'s ``named`` for
    ``loss.naming_weight`` to supervise with the first named object's words, so that the one vector the decoder
    reads keeps which object the instruction names. The logits do not read it either.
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
        nav_guess: bool = False,
        guess_size: int = 32,
        grid_extent_m: float | None = None,
        grid_cell_m: float | None = None,
        work_stride: int = 1,
        fused_referent: bool = False,
        normalize_bev: bool = False,
        coordinates: bool = False,
        name_referent: bool = False,
    ) -> None:
        super().__init__()
        if work_stride < 1 or grid_size % work_stride:
            raise ValueError(f"work_stride {work_stride} must be a positive divisor of the grid size {grid_size}")
        self.work_stride = work_stride
        self.guess_norm, self.guess, self.referent = None, None, None
        if nav_guess or fused_referent or coordinates:
            if grid_extent_m is None or grid_cell_m is None:
                raise ValueError(
                    "nav_guess, fused_referent and coordinates need grid_extent_m and grid_cell_m, the cells they span"
                )
            grid = BEVGrid(grid_extent_m, grid_cell_m)
        if coordinates:
            self.register_buffer("coordinates", coordinate_channels(grid, grid_size // work_stride), persistent=False)
        else:
            self.coordinates = None
        if fused_referent:
            self.register_buffer("working_centres", cell_centres(grid, grid_size // work_stride), persistent=False)
            self.referent = nn.Conv2d(fused_channels, 1, 1)
        if nav_guess:
            if grid.size % guess_size:
                raise ValueError(f"guess_size {guess_size} must divide the grid size {grid.size}")
            self.register_buffer("centres", cell_centres(grid, guess_size), persistent=False)
            self.guess_norm = nn.LayerNorm(nav_dim)
            self.guess = nn.Linear(nav_dim, guess_size * guess_size)
        self.namer = ReferentNamer(nav_dim) if name_referent else None
        self.bev_norm = nn.BatchNorm2d(bev_channels) if normalize_bev else nn.Identity()
        self.nav_to_bev = NavToBEV(nav_dim, grid_size // work_stride, nav_channels, start_size)
        extra = 0 if self.coordinates is None else len(self.coordinates)
        self.fuser = conv_bn_relu(bev_channels + nav_channels + extra, fused_channels)
        self.backbone = nn.Identity() if backbone is None else backbone
        width = fused_channels if backbone is None else backbone.out_channels
        self.decoder = nn.Sequential(conv_bn_relu(width, width), conv_bn_relu(width, width), nn.Conv2d(width, 1, 1))

    def forward(
        self, bev: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> torch.Tensor | FusionOutput:
        stride = self.work_stride
        if stride > 1:
            bev = F.avg_pool2d(bev, stride)
        inputs = [self.bev_norm(bev), self.nav_to_bev(nav)]
        if self.coordinates is not None:
            inputs.append(self.coordinates.to(bev.dtype).expand(len(bev), -1, -1, -1))
        fused = self.fuser(torch.cat(inputs, dim=1))
        logits = self.decoder(self.backbone(fused))
        if stride > 1:
            logits = F.interpolate(logits, scale_factor=stride, mode="bilinear", align_corners=False)
        logits = logits[:, 0]
        if self.guess is None and self.referent is None and self.namer is None:
            return logits
        # float32 under autocast too: the distributions over the cells and the losses taken on them
        referent, guess = None, None
        if self.referent is not None:
            log_p = torch.log_softmax(self.referent(fused).float().flatten(1), dim=-1)[:, None]
            referent = Referent(log_p, self.working_centres)
        if self.guess is not None:
            log_p = torch.log_softmax(self.guess(self.guess_norm(nav)).float(), dim=-1)[:, None]
            guess = Referent(log_p, self.centres)
        named = None if self.namer is None else self.namer(nav)
        return FusionOutput(logits, referent, guess, named)

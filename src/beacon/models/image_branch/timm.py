"""``image_branch=timm``: a pretrained timm image encoder's dense features, lifted to BEV.

The encoder (:class:`DenseTimmEncoder`) is a timm architecture by name with ``features_only``: the feature maps at
``out_indices``, each resampled to the first one's stride and concatenated, then a 1×1 conv-BN-ReLU to
``encoder_channels``. Its weights come from a local safetensors file whose metadata names the architecture it was
saved from, or from a folder of the shipped foundation (``weights: tiny-image-encoder``, src/beacon/zoo/, each file
checked against its model card's sha256). The tiny preset's pretrained encoder is built this way by
``python -m beacon.pretrain pretrain=image_encoder`` (docs/foundation.md); a DINOv2 or any other timm model is the
same component with another ``model_name`` and file.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from beacon import zoo
from beacon.geometry import BEVGrid
from beacon.models.image_branch.lift import RGB_CHANNELS, lift_to_bev, with_raw_colour
from beacon.models.image_branch.pretrained import PretrainedImageBranch
from beacon.registry import register


class DenseTimmEncoder(nn.Module):
    """rgb (N, 3, H, W) in [0, 1] -> (N, channels, H / stride, W / stride), ``stride`` the first feature map's.

    ImageNet normalisation, the timm backbone's maps at ``out_indices`` (bilinear to the first map's size), concat,
    1×1 conv (no bias) → BN → ReLU. :meth:`metadata` is what a weights file records to rebuild it."""

    def __init__(self, model_name: str, out_indices: tuple[int, ...] = (1, 2, 3), channels: int = 64) -> None:
        super().__init__()
        import timm  # on use: importing timm costs every command's start about a second and a half
        from timm.data import IMAGENET_DEFAULT_MEAN, IMAGENET_DEFAULT_STD

        self.model_name, self.out_indices, self.channels = model_name, tuple(int(i) for i in out_indices), channels
        self.backbone = timm.create_model(
            model_name, pretrained=False, features_only=True, out_indices=self.out_indices
        )
        self.stride = int(self.backbone.feature_info.reduction()[0])
        widths = sum(self.backbone.feature_info.channels())
        self.fuse = nn.Sequential(nn.Conv2d(widths, channels, 1, bias=False), nn.BatchNorm2d(channels), nn.ReLU())
        self.register_buffer("mean", torch.tensor(IMAGENET_DEFAULT_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_DEFAULT_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        maps = self.backbone((rgb - self.mean) / self.std)
        size = maps[0].shape[-2:]
        maps = [m if m.shape[-2:] == size else F.interpolate(m, size=size, mode="bilinear") for m in maps]
        return self.fuse(torch.cat(maps, dim=1))

    def metadata(self) -> dict[str, str]:
        return {
            "model_name": self.model_name,
            "out_indices": ",".join(map(str, self.out_indices)),
            "channels": str(self.channels),
        }


def load_encoder_weights(encoder: DenseTimmEncoder, weights: str) -> None:
    """Load a weights file (a path, or a folder of the shipped foundation by name) into ``encoder``; refuse a file
    saved from another architecture, naming both."""
    from safetensors import safe_open

    path = zoo.verified_file(weights, "model.safetensors") if zoo.is_entry(weights) else Path(weights).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"image encoder weights {path} do not exist (weights are never downloaded)")
    with safe_open(str(path), framework="pt") as handle:
        saved = handle.metadata() or {}
        state = {key: handle.get_tensor(key) for key in handle.keys()}  # noqa: SIM118 (safe_open has no iterator)
    mismatch = {k: (saved.get(k), v) for k, v in encoder.metadata().items() if saved.get(k, v) != v}
    if mismatch:
        raise ValueError(f"{path} holds another encoder: (file, config) = {mismatch}")
    encoder.load_state_dict(state)


@register("image_branch", "timm")
class TimmImageBranch(PretrainedImageBranch):
    """Views → :class:`DenseTimmEncoder` (frozen with ``freeze``) → 1×1 conv to ``out_channels`` → lifted to BEV.

    rgb (B, V, 3, H, W) in [0, 1] with H, W multiples of the encoder's stride, depth (B, V, H, W), intrinsics
    (B, V, 3, 3), cam_to_agent (B, V, 4, 4) -> (B, out_channels, G, G). A frozen encoder gets no gradient, runs
    without autograd and stays in eval mode whatever ``train()`` says; the projection is trained. Without
    ``weights`` the encoder is randomly initialised, with a warning. With ``raw_colour`` (beyond the paper) the last
    three of the ``out_channels`` are not learnt: each encoder-stride block's mean R, G, B, lifted beside the
    projection's ``out_channels - 3``, as the tiny CNN's ``raw_colour``.
    """

    PRETRAINED = "encoder"

    def __init__(
        self,
        grid_extent_m: float,
        grid_cell_m: float,
        model_name: str,
        weights: str | None = None,
        out_indices: tuple[int, ...] = (1, 2, 3),
        encoder_channels: int = 64,
        out_channels: int = 32,
        freeze: bool = True,
        z_min: float = -0.1,
        z_max: float = 2.0,
        scatter_backend: str = "torch",
        feature_cache_mb: float = 0.0,
        raw_colour: bool = False,
    ) -> None:
        super().__init__()
        if not z_max > z_min:
            raise ValueError(f"need z_max > z_min, got {z_min}, {z_max}")
        projected = out_channels - RGB_CHANNELS if raw_colour else out_channels
        if projected < 1:
            raise ValueError(
                f"raw_colour takes {RGB_CHANNELS} of out_channels and leaves the projection none: "
                f"out_channels={out_channels}"
            )
        self.raw_colour = raw_colour
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.out_channels = out_channels
        self.z_range = (z_min, z_max)
        self.scatter_backend = scatter_backend
        self.encoder = DenseTimmEncoder(model_name, tuple(out_indices), encoder_channels)
        if weights is None:
            warnings.warn(
                f"image_branch=timm: {model_name} is RANDOMLY INITIALISED (no weights given)", UserWarning, stacklevel=2
            )
        else:
            load_encoder_weights(self.encoder, weights)
        self.freeze_pretrained(freeze)
        if freeze:  # it only runs forward, where channels-last convolutions are faster on CPU (docs/benchmarks.md)
            self.encoder.to(memory_format=torch.channels_last)
        self.cache_features(feature_cache_mb)
        self.project = nn.Conv2d(encoder_channels, projected, 1)

    def _encode(self, images: torch.Tensor) -> torch.Tensor:
        """images (N, 3, H, W) -> the encoder's features (N, encoder_channels, H / stride, W / stride), run
        channels-last when the encoder is frozen (it is held so)."""
        if self.freeze:
            images = images.contiguous(memory_format=torch.channels_last)
        return self.encoder(images).contiguous()

    def forward(
        self, rgb: torch.Tensor, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
    ) -> torch.Tensor:
        height, width = rgb.shape[-2:]
        stride = self.encoder.stride
        if height % stride or width % stride:
            raise ValueError(f"image size {height}×{width} must be a multiple of the encoder's stride {stride}")
        views = rgb.flatten(0, 1)
        features = self.project(self.run_pretrained(self._encode, views))
        if self.raw_colour:
            features = with_raw_colour(features, views)
        return lift_to_bev(features, depth, intrinsics, cam_to_agent, self.grid, self.z_range, self.scatter_backend)

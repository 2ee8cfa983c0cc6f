"""The paper's image branch: a frozen DINOv2 ViT-S/14 (timm ``vit_small_patch14_dinov2``), lifted to BEV.

Weights come only from a local file (``weights_path``: safetensors, or a state dict saved with ``torch.save``);
nothing is ever downloaded. The file may be a timm or an original DINOv2 checkpoint: timm's
``checkpoint_filter_fn`` converts the latter and resamples the position embedding to ``image_size``. The model is
built with ``dynamic_img_size=True``, so other multiples of 14 work too (the embedding is interpolated per call).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.image_branch.lift import lift_to_bev
from beacon.models.image_branch.pretrained import PretrainedImageBranch
from beacon.registry import register
from beacon.safe_load import load_checkpoint

MODEL_NAME = "vit_small_patch14_dinov2"
PATCH_SIZE = 14


def load_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """Tensors of a local ``.safetensors`` file or of a ``torch.save``d state dict (loaded with weights_only)."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"DINOv2 weights file {path} does not exist (weights are never downloaded)")
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path))
    return load_checkpoint(path)


@register("image_branch", "dinov2_vits14")
class DINOv2ImageBranch(PretrainedImageBranch):
    """ImageNet-normalised views → DINOv2 patch tokens (h = H/14, w = W/14) → 1×1 conv to C → lifted.

    rgb (B, V, 3, H, W) in [0, 1] with H, W multiples of 14, depth (B, V, H, W), intrinsics (B, V, 3, 3),
    cam_to_agent (B, V, 4, 4) -> (B, out_channels, G, G). With ``freeze`` (the paper's setting) the backbone gets
    no gradient and stays in eval mode whatever ``train()`` says; the 1×1 projection is trained.
    """

    def __init__(
        self,
        grid_extent_m: float,
        grid_cell_m: float,
        image_size: int = 224,
        out_channels: int = 32,
        weights_path: str | None = None,
        freeze: bool = True,
        z_min: float = -0.1,
        z_max: float = 2.0,
        scatter_backend: str = "torch",
    ) -> None:
        super().__init__()
        if image_size % PATCH_SIZE or not z_max > z_min:
            raise ValueError(
                f"need image_size a multiple of {PATCH_SIZE} and z_max > z_min, got {image_size}, {z_min}, {z_max}"
            )
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.out_channels = out_channels
        self.z_range = (z_min, z_max)
        self.scatter_backend = scatter_backend
        import timm  # on use: importing timm costs every command's start about a second and a half
        from timm.data import IMAGENET_DEFAULT_MEAN, IMAGENET_DEFAULT_STD
        from timm.models.vision_transformer import checkpoint_filter_fn

        self.backbone = timm.create_model(
            MODEL_NAME, pretrained=False, img_size=image_size, dynamic_img_size=True, num_classes=0
        )
        if weights_path is None:
            warnings.warn(
                f"DINOv2ImageBranch: weights_path is None, so the {MODEL_NAME} backbone is RANDOMLY INITIALISED "
                "(no pretrained DINOv2 features); pass a local weights file to use the paper's frozen DINOv2",
                stacklevel=2,
            )
        else:
            state = checkpoint_filter_fn(load_state_dict(weights_path), self.backbone)
            self.backbone.load_state_dict(state)
        self.freeze_pretrained(freeze)
        self.project = nn.Conv2d(self.backbone.embed_dim, out_channels, 1)
        self.register_buffer("mean", torch.tensor(IMAGENET_DEFAULT_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_DEFAULT_STD).view(1, 3, 1, 1), persistent=False)

    def forward(
        self, rgb: torch.Tensor, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
    ) -> torch.Tensor:
        height, width = rgb.shape[-2:]
        if height % PATCH_SIZE or width % PATCH_SIZE:
            raise ValueError(f"image size {height}×{width} must be a multiple of the patch size {PATCH_SIZE}")
        images = (rgb.flatten(0, 1) - self.mean) / self.std
        tokens = self.run_pretrained(self.backbone.forward_features, images)  # (B·V, prefix + h·w, D)
        patches = tokens[:, self.backbone.num_prefix_tokens :]
        patch_map = patches.transpose(1, 2).reshape(patches.shape[0], -1, height // PATCH_SIZE, width // PATCH_SIZE)
        features = self.project(patch_map)
        return lift_to_bev(features, depth, intrinsics, cam_to_agent, self.grid, self.z_range, self.scatter_backend)

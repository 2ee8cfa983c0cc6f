"""The Geometry-Aware BEV encoder: free-space cue M, the image and geometry branches, and the gate."""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid, freespace_from_depth
from beacon.models.kinds import CompositionError, Gate, GeometryBranch, ImageBranch
from beacon.models.off_branch import is_off


def refuse_both_branches_off(image_branch: object, geometry_branch: object) -> None:
    """CompositionError when both branches (instances, or classes such as configs' ``_target_``) are off."""
    if is_off(image_branch) and is_off(geometry_branch):
        raise CompositionError(
            "both BEV branches are off (image_branch=none, geometry_branch=none), so F_BEV would "
            "hold only the free-space cue; switch one on or use a head that does not use F_BEV"
        )


class BEVEncoder(nn.Module):
    """rgb uint8 (B, V, 3, H, W), depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4)
    -> F_BEV (B, out_channels, G, G).

    M = ``freespace_from_depth`` (casting every ``freespace_pixel_stride``-th pixel's ray, no gradient); each
    branch that is on runs (the image branch on rgb / 255), an off one is passed to the gate as None.
    """

    def __init__(
        self,
        image_branch: ImageBranch,
        geometry_branch: GeometryBranch,
        gate: Gate,
        grid_extent_m: float,
        grid_cell_m: float,
        freespace_pixel_stride: int = 2,
    ) -> None:
        super().__init__()
        refuse_both_branches_off(image_branch, geometry_branch)
        self.grid = BEVGrid(grid_extent_m, grid_cell_m)
        for name, branch in (("image", image_branch), ("geometry", geometry_branch)):
            given = branch.out_channels
            expected = getattr(gate, f"{name}_channels", given)
            if expected != given:
                raise ValueError(f"the gate expects {expected} {name} channels but the {name} branch gives {given}")
            branch_grid = getattr(branch, "grid", self.grid)
            if branch_grid != self.grid:
                raise ValueError(f"the {name} branch is built on {branch_grid}, the encoder on {self.grid}")
        self.image_branch = image_branch
        self.geometry_branch = geometry_branch
        self.gate = gate
        self.freespace_pixel_stride = freespace_pixel_stride

    @property
    def out_channels(self) -> int:
        return self.gate.out_channels

    def forward(
        self, rgb: torch.Tensor, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
    ) -> torch.Tensor:
        if rgb.dtype != torch.uint8:
            raise TypeError(f"BEVEncoder takes uint8 rgb (B, V, 3, H, W), got {rgb.dtype}")
        with torch.no_grad():
            freespace = freespace_from_depth(
                depth, intrinsics, cam_to_agent, self.grid, pixel_stride=self.freespace_pixel_stride
            )[:, None]
        image = None
        if not is_off(self.image_branch):
            image = self.image_branch(rgb.float() / 255.0, depth, intrinsics, cam_to_agent)
        geometry = None
        if not is_off(self.geometry_branch):
            geometry = self.geometry_branch(depth, intrinsics, cam_to_agent)
        return self.gate(image, freespace, geometry)

"""``image_branch=none``: no image branch (the geom_only ablation)."""

from __future__ import annotations

from beacon.models.off_branch import OffBranch
from beacon.registry import register


@register("image_branch", "none")
class OffImageBranch(OffBranch):
    """No image branch (the geom_only ablation)."""

    branch = "image branch"

"""``geometry_branch=none``: no geometry branch (the img_only ablation)."""

from __future__ import annotations

from beacon.models.off_branch import OffBranch
from beacon.registry import register


@register("geometry_branch", "none")
class OffGeometryBranch(OffBranch):
    """No geometry branch (the img_only ablation)."""

    branch = "geometry branch"

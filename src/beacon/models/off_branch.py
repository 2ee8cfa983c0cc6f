"""What the "off" BEV branches of the ablations (img_only, geom_only) share: ``image_branch=none`` and
``geometry_branch=none`` mark a branch as absent.

An off branch has ``out_channels`` 0 and cannot be called; the encoder tests :func:`is_off` and passes None to the
gate in its place, so "off" never means a tensor of zeros.
"""

from __future__ import annotations

from typing import NoReturn

from torch import nn


class OffBranch(nn.Module):
    """A BEV branch that is switched off: no features, no parameters."""

    out_channels = 0
    branch = "BEV branch"

    def forward(self, *args: object, **kwargs: object) -> NoReturn:
        raise RuntimeError(
            f"the {self.branch} is off ({type(self).__name__}) and produces no features; "
            "check beacon.models.off_branch.is_off(component) and pass None in its place"
        )


def is_off(component: object) -> bool:
    """True when ``component`` (an instance, or a class such as a config's ``_target_``) is an off branch."""
    cls = component if isinstance(component, type) else type(component)
    return issubclass(cls, OffBranch)

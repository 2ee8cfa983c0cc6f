"""Naming the first referred object from a vector ([NAV], or a fusion's reference vector): the readout
``fusion.name_referent`` adds for ``loss.naming_weight``."""

from __future__ import annotations

import torch
from torch import nn

from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS, first_reference

#: The category classes: the catalogue's categories in order.
CATEGORY_CLASSES = tuple(c.name for c in CATEGORIES)
#: The colour classes: the catalogue's colours in order, then "none" (the phrase names the category alone).
COLOUR_CLASSES = (*COLOURS, None)


def reference_classes(instruction: str) -> tuple[int, int]:
    """(index in CATEGORY_CLASSES, index in COLOUR_CLASSES) of the object a landmark instruction names first
    (:func:`~beacon.sim.procedural.catalogue.first_reference`)."""
    category, colour = first_reference(instruction)
    return CATEGORY_CLASSES.index(category), COLOUR_CLASSES.index(colour)


class ReferentNamer(nn.Module):
    """vector (..., W) -> (category logits (..., K), colour logits (..., C + 1)): linear maps of its LayerNorm, in
    float32 under autocast too (the cross-entropy is taken on them)."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.category = nn.Linear(width, len(CATEGORY_CLASSES))
        self.colour = nn.Linear(width, len(COLOUR_CLASSES))

    def forward(self, vector: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        normed = self.norm(vector)
        return self.category(normed).float(), self.colour(normed).float()

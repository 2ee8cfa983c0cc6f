"""``loss=region_bce``: BCE of every BEV cell against the geodesic target region (paper §IV-D), plus, beyond the
paper and off by default, the referent supervision of :mod:`beacon.models.loss.referent_cross_entropy`, the same
cross-entropy for the fusion's guess of the target, a cross-entropy naming the referred object (read off [NAV] or the
fusion's first reference vector), the target's offset from the referred object
(:mod:`beacon.models.loss.referent_offset`), and the same naming read off the fusion's key at the referred object's
cell."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from beacon.models.fusion.referent_namer import reference_classes
from beacon.models.kinds import HeadOutput
from beacon.models.loss.referent_cross_entropy import referent_loss, referred_targets
from beacon.models.loss.referent_offset import offset_loss
from beacon.models.loss.terms import TermsLoss
from beacon.registry import register


@register("loss", "region_bce")
class RegionBCELoss(TermsLoss):
    """Mean over cells of BCE(logits, region_mask); cells outside the region are the explicit negatives.
    ``pos_weight`` > 1 up-weights the (few) region cells. ``referent_weight`` > 0 adds that times the referent
    cross-entropy (needs a fusion that locates referents, ``fusion=referent``, and a dataset with ``referred_xy``);
    ``guess_weight`` > 0 adds that times the same cross-entropy of the fusion's guess of the target
    (``fusion.nav_guess``) against ``target_xy``, on every sample of every family inside the grid; ``naming_weight``
    > 0 adds that times the cross-entropy of the fusion's naming of the first referred object
    (``fusion.name_referent``, read off [NAV] or, with ``fusion.name_from=reference``, off r_1) against the category
    and the colour word of the landmark instructions (the sum of the two, averaged over the batch's landmark
    samples; 0 in a batch without one); ``key_naming_weight`` > 0 adds
    that times the same cross-entropy of the naming read off the key (``fusion.name_keys``) at the working cell
    nearest the first referred object, on the landmark samples with it in the grid; ``offset_weight`` > 0 adds that
    times the smooth-L1 of the fusion's offset of the target from the first referent (``fusion.offset_guess``)
    against the true one, on the samples with a referred object in the grid."""

    requires = "heatmap"

    def __init__(
        self,
        pos_weight: float = 1.0,
        referent_weight: float = 0.0,
        referent_sigma_m: float = 0.4,
        grid_extent_m: float = 6.4,
        guess_weight: float = 0.0,
        naming_weight: float = 0.0,
        offset_weight: float = 0.0,
        key_naming_weight: float = 0.0,
    ) -> None:
        super().__init__()
        weights = dict(
            referent_weight=referent_weight,
            guess_weight=guess_weight,
            naming_weight=naming_weight,
            offset_weight=offset_weight,
            key_naming_weight=key_naming_weight,
        )
        if min(weights.values()) < 0 or referent_sigma_m <= 0:
            raise ValueError(
                f"need every loss weight >= 0 and referent_sigma_m > 0, got {weights}, referent_sigma_m "
                f"{referent_sigma_m}"
            )
        self.pos_weight, self.referent_weight, self.guess_weight = pos_weight, referent_weight, guess_weight
        self.naming_weight, self.offset_weight, self.key_naming_weight = naming_weight, offset_weight, key_naming_weight
        self.referent_sigma_m, self.grid_extent_m = referent_sigma_m, grid_extent_m

    def terms(self, output: HeadOutput, batch: dict) -> dict[str, torch.Tensor]:
        """{"region": the BCE} and, when their weights are > 0, "referent", "guess", "naming", "key_naming" and
        "offset", each times its weight."""
        if output.kind != "heatmap":
            raise ValueError(f"loss=region_bce needs a heatmap head, got a {output.kind} head; use loss=point")
        logits = output.logits.float()  # the loss in float32 under autocast too
        target = batch["region_mask"].to(logits.dtype)
        weight = torch.tensor(self.pos_weight, dtype=logits.dtype, device=logits.device)
        terms = {"region": nn.functional.binary_cross_entropy_with_logits(logits, target, pos_weight=weight)}
        if self.referent_weight > 0:
            if output.referent is None:
                raise ValueError(
                    "loss.referent_weight > 0 needs a fusion that locates the referred objects "
                    "(model/fusion=referent, or convfuser with model.fusion.fused_referent=true)"
                )
            referred = batch.get("referred_xy") or [None] * len(target)
            extra = referent_loss(output.referent, referred, self.referent_sigma_m, self.grid_extent_m)
            terms["referent"] = self.referent_weight * extra
        if self.guess_weight > 0:
            if output.guess is None:
                raise ValueError(
                    "loss.guess_weight > 0 needs a fusion that guesses the target "
                    "(model/fusion=referent or convfuser with model.fusion.nav_guess=true)"
                )
            targets = [[point] for point in batch["target_xy"].tolist()]
            extra = referent_loss(output.guess, targets, self.referent_sigma_m, self.grid_extent_m)
            terms["guess"] = self.guess_weight * extra
        if self.naming_weight > 0:
            if output.named is None:
                raise ValueError(
                    "loss.naming_weight > 0 needs a fusion that names the referent (model.fusion.name_referent=true)"
                )
            terms["naming"] = self.naming_weight * naming_loss(output.named, batch)
        if self.key_naming_weight > 0:
            if output.key_named is None or output.referent is None:
                raise ValueError(
                    "loss.key_naming_weight > 0 needs a fusion that names its keys (model/fusion=referent with "
                    "model.fusion.name_keys=true)"
                )
            referred = batch.get("referred_xy") or [None] * len(target)
            extra = key_naming_loss(output.key_named, output.referent.cells, referred, batch, self.grid_extent_m)
            terms["key_naming"] = self.key_naming_weight * extra
        if self.offset_weight > 0:
            if output.offset is None:
                raise ValueError(
                    "loss.offset_weight > 0 needs a fusion that reads the target's offset from the referent "
                    "(model/fusion=referent with model.fusion.offset_guess=true)"
                )
            referred = batch.get("referred_xy") or [None] * len(target)
            extra = offset_loss(output.offset, referred, batch["target_xy"], self.grid_extent_m)
            terms["offset"] = self.offset_weight * extra
        return terms


def naming_loss(named: tuple[torch.Tensor, torch.Tensor], batch: dict, rows: list[int] | None = None) -> torch.Tensor:
    """Cross-entropy of the category (B, K) and colour (B, C + 1) logits against the first referred object's words,
    summed, averaged over ``rows`` (default: the landmark samples of the batch, ``family``; words from
    ``instruction``); 0 without one."""
    category_logits, colour_logits = named
    if rows is None:
        rows = [i for i, family in enumerate(batch["family"]) if family == "landmark"]
    if not rows:
        return category_logits.sum() * 0.0
    labels = torch.tensor([reference_classes(batch["instruction"][i]) for i in rows], device=category_logits.device)
    rows = torch.tensor(rows, device=category_logits.device)
    return nn.functional.cross_entropy(category_logits[rows], labels[:, 0]) + nn.functional.cross_entropy(
        colour_logits[rows], labels[:, 1]
    )


def key_naming_loss(
    key_named: tuple[torch.Tensor, torch.Tensor],
    centres: torch.Tensor,
    referred_xy: Sequence[Sequence[Sequence[float]] | None],
    batch: dict,
    extent_m: float,
) -> torch.Tensor:
    """Per-cell category (B, S², K) and colour (B, S², C + 1) logits, the centres (S², 2) metres of the same cells in
    the same order (the fusion's :class:`Referent` cells) -> the :func:`naming_loss` of each landmark sample's logits
    at the cell nearest its first referred object, over the landmark samples with one inside the grid; 0 without."""
    origins, inside = referred_targets(referred_xy, 1, extent_m)
    rows = [i for i, family in enumerate(batch["family"]) if family == "landmark" and inside[i, 0]]
    squared = ((centres[None] - origins[:, :1].to(centres)) ** 2).sum(-1)  # (B, S²)
    cell = squared.argmin(dim=1).to(key_named[0].device)
    picked = torch.arange(len(cell), device=cell.device)
    return naming_loss((key_named[0][picked, cell], key_named[1][picked, cell]), batch, rows)

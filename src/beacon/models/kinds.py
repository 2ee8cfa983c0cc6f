"""The model's component kinds and their interfaces (docs/architecture.md). Shapes follow docs/geometry.md.

B batch, V views, H×W image, G BEV grid side, T tokens, D language-model width.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import torch

from beacon.registry import define_kind


class CompositionError(ValueError):
    """A combination of components that cannot work together, with the reason."""


@dataclass
class VLMOutput:
    """F_NAV (B, D): the final hidden state at [NAV]; ``hidden`` (B, T, D) final hidden states with
    ``hidden_mask`` (B, T) marking the instruction tokens and [NAV]; ``logits`` (B, T, vocab) when asked for, and
    Stage-1 ``labels`` (B, T) (−100 except on answer tokens) when answers were given."""

    nav: torch.Tensor
    hidden: torch.Tensor
    hidden_mask: torch.Tensor
    logits: torch.Tensor | None = None
    labels: torch.Tensor | None = None


@runtime_checkable
class VLM(Protocol):
    """The Ego-Aligned VLM: four views, the instruction and [NAV] -> :class:`VLMOutput`.

    Takes the batch (``rgb`` uint8 (B, V, 3, H, W), ``depth``, ``intrinsics``, ``cam_to_agent``, ``input_ids``,
    ``attention_mask``); ``hidden_size`` is D."""

    hidden_size: int

    def __call__(self, batch: dict, with_logits: bool = False) -> VLMOutput: ...


@runtime_checkable
class PositionEncoding3D(Protocol):
    """Adds an ego-centric 3D position encoding to vision patch tokens.

    features (N, P, C), patch_xyz (N, P, 3) agent-frame metres, valid (N, P) bool -> (N, P, C)."""

    def __call__(self, features: torch.Tensor, patch_xyz: torch.Tensor, valid: torch.Tensor) -> torch.Tensor: ...


@runtime_checkable
class ImageBranch(Protocol):
    """Dense image features lifted to the BEV grid with depth and calibration.

    rgb float (B, V, 3, H, W) in [0, 1], depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4)
    -> (B, out_channels, G, G)."""

    out_channels: int

    def __call__(
        self, rgb: torch.Tensor, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
    ) -> torch.Tensor: ...


@runtime_checkable
class GeometryBranch(Protocol):
    """Depth points voxelised and encoded by a 3D conv encoder, height collapsed.

    depth (B, V, H, W), intrinsics (B, V, 3, 3), cam_to_agent (B, V, 4, 4) -> (B, out_channels, G, G)."""

    out_channels: int

    def __call__(self, depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor) -> torch.Tensor: ...


@runtime_checkable
class Gate(Protocol):
    """Mixes the BEV sources and projects them: F_BEV = φ([(1−G)⊙F_img, M, G⊙F_geom]) for the learned gate.

    image (B, Ci, G, G) or None, freespace M (B, 1, G, G), geometry (B, Cg, G, G) or None -> (B, out_channels, G, G).
    A branch that is off is passed as None (absent, not zeros); its channel count is then 0."""

    image_channels: int
    geometry_channels: int
    out_channels: int

    def __call__(
        self, image: torch.Tensor | None, freespace: torch.Tensor, geometry: torch.Tensor | None
    ) -> torch.Tensor: ...


@dataclass
class Referent:
    """Where a fusion locates the objects an instruction names: ``log_p`` (B, R, S²) log-distributions over its
    S × S working cells (one per referent slot, each summing to 1), ``cells`` (S², 2) those cells' centres in
    agent-frame metres."""

    log_p: torch.Tensor
    cells: torch.Tensor


@dataclass
class FusionOutput:
    """A fusion's logits (B, G, G) with what it located on the way, for losses that supervise it: ``referent``, the
    named objects; ``guess``, where the target itself is, read off [NAV] alone (a one-slot :class:`Referent`);
    ``named``, the first named object's category (B, K) and colour (B, C + 1, the last for none) logits read off
    [NAV] alone (``fusion=referent`` with ``name_from=reference``: off its first reference vector alone);
    ``offset``, the target's offset (B, 2) metres along and across the agent→first-referent direction, read off
    [NAV] alone; ``key_named``, the same category (B, S², K) and colour (B, S², C + 1) logits read off every working
    cell's key (``fusion=referent`` with ``name_keys``)."""

    logits: torch.Tensor
    referent: Referent | None = None
    guess: Referent | None = None
    named: tuple[torch.Tensor, torch.Tensor] | None = None
    offset: torch.Tensor | None = None
    key_named: tuple[torch.Tensor, torch.Tensor] | None = None


@runtime_checkable
class Fusion(Protocol):
    """The post-fusion decoder: F_BEV (B, C, G, G) and F_NAV (B, D), with the VLM's final hidden states (B, T, D)
    and their mask (B, T) for instruction-conditioned variants -> one logit per cell (B, G, G), or a
    :class:`FusionOutput` holding them."""

    def __call__(
        self, bev: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> torch.Tensor | FusionOutput: ...


@dataclass
class HeadOutput:
    """What a head predicts: a heatmap (``logits`` (B, G, G)) or a point (``xy`` (B, 2) agent-frame metres);
    ``referent`` when the fusion located the referred objects and ``guess`` (log_p (B, 1, S²)) when it guessed the
    target from [NAV], each a :class:`Referent` as in :class:`FusionOutput`; ``named`` when it named the referent
    and ``offset`` when it read the target's offset from the referent off [NAV], ``key_named`` when it named every
    cell's key (:class:`FusionOutput`'s)."""

    kind: str
    logits: torch.Tensor | None = None
    xy: torch.Tensor | None = None
    referent: Referent | None = None
    guess: Referent | None = None
    named: tuple[torch.Tensor, torch.Tensor] | None = None
    offset: torch.Tensor | None = None
    key_named: tuple[torch.Tensor, torch.Tensor] | None = None

    def probability(self) -> torch.Tensor | None:
        """The affordance heatmap σ(logits) (B, G, G) in float32; None for a point head."""
        return None if self.logits is None else torch.sigmoid(self.logits.float())


@runtime_checkable
class Head(Protocol):
    """Turns the VLM output (and F_BEV when it uses one) into a :class:`HeadOutput`; ``predict_xy`` gives the
    navigation target (B, 2) in metres (the argmax cell's centre for heatmaps)."""

    output: str  # "heatmap" or "point"
    uses_bev: bool

    def __call__(
        self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor, bev: torch.Tensor | None
    ) -> HeadOutput: ...

    def predict_xy(self, output: HeadOutput) -> torch.Tensor: ...


@runtime_checkable
class Loss(Protocol):
    """Scalar training loss of a :class:`HeadOutput` (or LM logits for Stage 1) against the batch. A Stage-2 loss
    (``requires`` is the head output it scores, "heatmap" or "point") also has ``terms(output, batch)`` ->
    {name: scalar}, whose sum is the loss and which training logs one by one
    (:class:`beacon.models.loss.terms.TermsLoss`)."""

    def __call__(self, output, batch: dict) -> torch.Tensor: ...


define_kind("vlm", VLM, "Ego-Aligned VLM: views + instruction + [NAV] to F_NAV and hidden states")
define_kind("pos3d", PositionEncoding3D, "ego-centric 3D position encoding added to vision patch tokens")
define_kind("image_branch", ImageBranch, "image features lifted to BEV by depth and calibration (F_BEV^Img)")
define_kind(
    "geometry_branch", GeometryBranch, "voxelised depth through a 3D conv encoder, height collapsed (F_BEV^Geom)"
)
define_kind("gate", Gate, "mixes the BEV sources under the free-space cue and projects them to F_BEV")
define_kind("fusion", Fusion, "post-fusion decoder: F_BEV and F_NAV to one logit per BEV cell")
define_kind("head", Head, "VLM output (and F_BEV) to a heatmap or a point, with predict_xy")
define_kind("loss", Loss, "training objective: region BCE, point regression, language modelling")

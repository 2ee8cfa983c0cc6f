"""The composed BEACON model and its builder.

The builder instantiates each component from its config node (``model.<kind>``) and fills constructor arguments
that only exist at run time — named ``nav_dim`` (the VLM's hidden size D), ``bev_channels``, ``image_channels``,
``geometry_channels``, ``grid_size``, ``grid_extent_m``, ``grid_cell_m``, ``pos3d`` and ``fusion`` — into every
constructor that declares them and whose config does not set them. So a new component states what it needs by
naming it, and no edit elsewhere is needed to plug it in.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any

import torch
from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf
from torch import nn

from beacon import registry
from beacon.geometry import BEVGrid
from beacon.models.bev_encoder import BEVEncoder, refuse_both_branches_off
from beacon.models.kinds import CompositionError, HeadOutput, VLMOutput
from beacon.models.observations import distinct_observations, views_of

#: The model's component kinds, each a config group ``model/<kind>``: every kind of the registry, in the order
#: models/kinds.py defines them (the data flow of docs/architecture.md), then the scatter backend.
KINDS: tuple[str, ...] = tuple(sorted(registry.REGISTRY.kinds, key=lambda kind: kind == "scatter"))
__all__ = ["KINDS", "BeaconModel", "CompositionError", "ModelOutput", "build_model", "build_vlm"]


def instantiate_with(node: DictConfig | dict, context: dict[str, Any]) -> Any:
    """Instantiate ``node`` (with ``_target_``), adding the context values its constructor declares."""
    spec = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
    cls = get_class(spec.pop("_target_"))
    accepted = inspect.signature(cls.__init__).parameters
    extra = {k: v for k, v in context.items() if k in accepted and k not in spec}
    return cls(**spec, **extra)


@dataclass
class ModelOutput:
    vlm: VLMOutput
    head: HeadOutput | None
    bev: torch.Tensor | None = None  # F_BEV (B, C, G, G): depends on the views only, reusable for other instructions


class BeaconModel(nn.Module):
    """Ego-Aligned VLM → (Geometry-Aware BEV encoder) → head; ``loss`` scores the head's output (Stage 2)."""

    def __init__(
        self,
        vlm: nn.Module,
        head: nn.Module,
        loss: nn.Module,
        bev_encoder: BEVEncoder | None,
        names: dict[str, str] | None = None,
        scatter: object | None = None,
    ) -> None:
        super().__init__()
        self.scatter = scatter  # the scatter backend of the BEV branches (no parameters)
        self.vlm = vlm
        self.bev_encoder = bev_encoder
        self.head = head
        self.loss = loss
        self.names = names or {}

    def forward(self, batch: dict, bev: torch.Tensor | None = None) -> ModelOutput:
        """``bev``: F_BEV already computed for these views (another instruction about the same observation). Samples
        that share an observation (``batch["observation"]``) have their F_BEV encoded once."""
        vlm = self.vlm(batch)
        if bev is None and self.bev_encoder is not None:
            shared = distinct_observations(batch)
            views = views_of(batch, None if shared is None else shared[0])
            bev = self.bev_encoder(views["rgb"], views["depth"], views["intrinsics"], views["cam_to_agent"])
            if shared is not None:
                bev = bev[shared[1]]
        return ModelOutput(vlm, self.head(vlm.nav, vlm.hidden, vlm.hidden_mask, bev), bev)

    def predict_xy(self, output: ModelOutput) -> torch.Tensor:
        """(B, 2) agent-frame navigation targets in metres."""
        return self.head.predict_xy(output.head)

    def components(self) -> dict[str, object | None]:
        """kind -> component (None for a kind this model does not build), for inspection."""
        encoder = self.bev_encoder
        return {
            "scatter": self.scatter,
            "vlm": self.vlm,
            "pos3d": self.vlm.pos3d,
            "image_branch": encoder.image_branch if encoder is not None else None,
            "geometry_branch": encoder.geometry_branch if encoder is not None else None,
            "gate": encoder.gate if encoder is not None else None,
            "fusion": getattr(self.head, "fusion", None),
            "head": self.head,
            "loss": self.loss,
        }


def takes_fusion(head_cls: type) -> bool:
    """Whether a head class's constructor names a fusion (the builder then builds one for it)."""
    return "fusion" in inspect.signature(head_cls.__init__).parameters


def refuse_unknown_options(model_cfg: DictConfig) -> None:
    """Refuse an option that a component's class does not take (e.g. a key an experiment sets for one component
    left behind when a group override swaps in another), naming the kind, the key and the class."""
    for kind in KINDS:
        node = model_cfg.get(kind)
        if not isinstance(node, DictConfig) or "_target_" not in node:
            continue
        cls = get_class(node._target_)
        parameters = inspect.signature(cls.__init__).parameters
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
            continue
        unknown = sorted(set(node) - set(parameters) - {"_target_"})
        if unknown:
            raise CompositionError(
                f"model.{kind}: {cls.__name__} takes no option {', '.join(unknown)}; remove it "
                f"(e.g. ~model.{kind}.{unknown[0]} on the command line)"
            )


#: Loss weights whose term reads what a fusion option adds: (weight, the option, what it makes the fusion do, the
#: fusions that take it).
AIDED_LOSS_WEIGHTS = (
    ("guess_weight", "nav_guess", "guesses the target", "model/fusion=referent or convfuser"),
    ("naming_weight", "name_referent", "names the first referred object", "convfuser or referent"),
    ("offset_weight", "offset_guess", "reads the target's offset from the referent", "referent"),
    ("key_naming_weight", "name_keys", "names its keys", "referent"),
)


def check_composition(model_cfg: DictConfig) -> None:
    """Refuse combinations that cannot train, with the reason (raised before anything heavy is built)."""
    refuse_unknown_options(model_cfg)
    head = get_class(model_cfg.head._target_)
    loss = get_class(model_cfg.loss._target_)
    if not callable(getattr(loss, "terms", None)):
        raise CompositionError(
            f"loss {model_cfg.loss._target_} has no terms(output, batch), which Stage 2 logs and sums: subclass "
            "beacon.models.loss.terms.TermsLoss (docs/adding_a_module.md)"
        )
    if getattr(loss, "requires", None) not in (None, head.output):
        raise CompositionError(
            f"loss {model_cfg.loss._target_} needs a {loss.requires} head, but head "
            f"{model_cfg.head._target_} outputs a {head.output}"
        )
    if head.uses_bev:
        refuse_both_branches_off(
            get_class(model_cfg.image_branch._target_), get_class(model_cfg.geometry_branch._target_)
        )
    fusion = get_class(model_cfg.fusion._target_) if takes_fusion(head) else None
    locates = fusion is not None and (
        getattr(fusion, "locates_referents", False) or model_cfg.fusion.get("fused_referent", False)
    )
    if float(model_cfg.loss.get("referent_weight", 0.0)) > 0 and not locates:
        raise CompositionError(
            "loss.referent_weight > 0 needs a fusion that locates the named objects: model/fusion=referent, or "
            "convfuser with model.fusion.fused_referent=true, under a head that takes a fusion"
        )
    for weight, option, does, fusions in AIDED_LOSS_WEIGHTS:
        if float(model_cfg.loss.get(weight, 0.0)) > 0 and not (fusion is not None and model_cfg.fusion.get(option)):
            raise CompositionError(
                f"loss.{weight} > 0 needs a fusion that {does}: {fusions} with model.fusion.{option}=true, under a "
                "head that takes a fusion"
            )


def grid_context(grid: BEVGrid) -> dict[str, Any]:
    return {"grid_extent_m": grid.extent_m, "grid_cell_m": grid.cell_m, "grid_size": grid.size}


def build_vlm(model_cfg: DictConfig, grid: BEVGrid) -> nn.Module:
    """The Ego-Aligned VLM (with its 3D position encoding) alone: what Stage 1 trains."""
    context = grid_context(grid)
    pos3d = instantiate_with(model_cfg.pos3d, context)
    return instantiate_with(model_cfg.vlm, {**context, "pos3d": pos3d})


def build_model(model_cfg: DictConfig, grid: BEVGrid) -> BeaconModel:
    """The model described by the ``model`` config subtree on ``grid``: only what its head takes (the BEV encoder
    for a head that uses F_BEV, a fusion for a head whose constructor names one)."""
    check_composition(model_cfg)
    context = grid_context(grid)
    vlm = build_vlm(model_cfg, grid)
    context["nav_dim"] = vlm.hidden_size
    head_cls = get_class(model_cfg.head._target_)
    scatter, encoder = None, None
    if head_cls.uses_bev:
        scatter = instantiate_with(model_cfg.scatter, {})
        context["scatter_backend"] = scatter.name
        image = instantiate_with(model_cfg.image_branch, context)
        geometry = instantiate_with(model_cfg.geometry_branch, context)
        gate_context = {**context, "image_channels": image.out_channels, "geometry_channels": geometry.out_channels}
        gate = instantiate_with(model_cfg.gate, gate_context)
        encoder = BEVEncoder(image, geometry, gate, grid.extent_m, grid.cell_m)
        context["bev_channels"] = encoder.out_channels
    if takes_fusion(head_cls):
        context["fusion"] = instantiate_with(model_cfg.fusion, context)
    head = instantiate_with(model_cfg.head, context)
    loss = instantiate_with(model_cfg.loss, context)
    return BeaconModel(vlm, head, loss, encoder, component_names(model_cfg), scatter)


def component_names(model_cfg: DictConfig) -> dict[str, str]:
    """kind -> registered name of the class its config node targets."""
    by_path = {e.import_path: e.name for e in registry.entries()}
    return {kind: by_path.get(str(model_cfg[kind]._target_), str(model_cfg[kind]._target_)) for kind in KINDS}

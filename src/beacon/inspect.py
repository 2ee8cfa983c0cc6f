"""``python -m beacon.inspect [overrides] [json=true]``: what exactly the composed model is (a Hydra app of the root
config, conf/inspect.yaml; it writes no file).

For each component kind: the chosen name, its class, trainable and frozen parameter counts (an "off" component
appears under its own name with zero parameters), what trains inside the VLM (LoRA, projector, vision tower,
language model, the new tokens' embedding rows); the output type (heatmap or point) and the training stages.
Answers "what does this override change?" — compare two invocations.
"""

from __future__ import annotations

import json
from typing import Any

from omegaconf import DictConfig
from torch import nn

from beacon.config import command
from beacon.geometry import BEVGrid
from beacon.models.composed import KINDS, build_model, component_names


def _counts(module: object | None, exclude: tuple[nn.Module, ...] = ()) -> tuple[int, int]:
    if not isinstance(module, nn.Module):  # a kind this model does not build, or the (parameter-free) scatter backend
        return 0, 0
    skip = {id(p) for m in exclude if m is not None for p in m.parameters()}
    params = [p for p in module.parameters() if id(p) not in skip]
    return sum(p.numel() for p in params if p.requires_grad), sum(p.numel() for p in params if not p.requires_grad)


def describe(cfg) -> dict[str, Any]:
    """The inspection report of the model the config composes."""
    grid = BEVGrid(float(cfg.data.grid.extent_m), float(cfg.data.grid.cell_m))
    model = build_model(cfg.model, grid)
    modules = model.components()
    names = component_names(cfg.model)
    components = {}
    for kind in KINDS:
        module = modules[kind]
        # The VLM's count excludes its pos3d; the head's excludes the fusion decoder it owns.
        exclude = {"vlm": (modules["pos3d"],), "head": (modules["fusion"],)}.get(kind, ())
        trainable, frozen = _counts(module, exclude)
        components[kind] = {
            "name": names[kind] if module is not None else "none",
            "class": f"{type(module).__module__}.{type(module).__qualname__}" if module is not None else None,
            "trainable_params": trainable,
            "frozen_params": frozen,
        }
    report = {"components": components, "output": model.head.output, "stages": list(cfg.stages)}
    if hasattr(modules["vlm"], "trained_parts"):
        report["vlm_trained_parts"] = modules["vlm"].trained_parts()
    return report


@command("inspect")
def main(cfg: DictConfig) -> None:
    report = describe(cfg)
    if cfg.json:
        print(json.dumps(report, indent=2))
        return
    from beacon.terminal import print_table

    rows = [
        (kind, c["name"], c["class"] or "—", f"{c['trainable_params']:,}", f"{c['frozen_params']:,}")
        for kind, c in report["components"].items()
    ]
    print_table(
        f"{cfg.experiment_name} / {cfg.ablation_name}: output {report['output']}, stages "
        f"{' → '.join(report['stages'])}",
        ("kind", "name", "class", "trainable", "frozen"),
        rows,
    )
    if "vlm_trained_parts" in report:
        parts = report["vlm_trained_parts"]
        print_table("what trains in the VLM", tuple(parts), [tuple(f"{n:,}" for n in parts.values())])


if __name__ == "__main__":
    main()

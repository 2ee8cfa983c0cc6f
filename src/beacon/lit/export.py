"""Small exports of a trained stage: what training changed and nothing that was frozen.

An export folder holds:

    config.yaml                    the module's saved config (model subtree, grid, optimiser settings)
    adapter/                       the LoRA adapter in PEFT's format (adapter_config.json, adapter_model.safetensors)
    trainable.safetensors          every other trained tensor (projector, E3D, BEV encoder, head, BatchNorm
                                   statistics; of an embedding trained by rows, only those rows)
    tokenizer/                     the VLM's tokenizer

:func:`export_merged` instead folds the adapter into the language model and writes a self-contained folder
(``merged.safetensors`` with every weight, and a config with ``lora_rank: 0``). :func:`load_export` reads either.
``python -m beacon.export`` is the command.
"""

from __future__ import annotations

from pathlib import Path

import torch
import yaml
from safetensors.torch import load_file, save_file
from torch import nn

from beacon.lit.stages import STAGES, Stage1Module


def _vlm(module) -> nn.Module:
    return module.vlm if isinstance(module, Stage1Module) else module.model.vlm


def _trained_tensors(module) -> dict[str, torch.Tensor]:
    """Trained non-LoRA parameters (of an embedding trained by rows, only those rows) and every buffer (BatchNorm
    statistics and the like: small, and needed to reproduce the forward pass)."""
    vlm = _vlm(module)
    embedding = vlm.model.get_input_embeddings().weight
    parameters = dict(module.named_parameters())
    tensors = {}
    for name, parameter in parameters.items():
        if not parameter.requires_grad or "lora_" in name:
            continue
        if parameter is embedding and vlm.trained_rows is not None:
            tensors[f"{name}::rows"] = parameter.detach()[vlm.trained_rows].clone()
            tensors[f"{name}::row_ids"] = vlm.trained_rows.clone()
        else:
            tensors[name] = parameter.detach().clone()
    for name, value in module.state_dict().items():
        if name not in parameters and "lora_" not in name:
            tensors[name] = value.detach().clone()
    return {k: v.contiguous() for k, v in tensors.items()}


def export(module, folder: str | Path) -> Path:
    """Write the small export of a Stage-1 or Stage-2 module."""
    from peft import get_peft_model_state_dict

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stage = "stage1" if isinstance(module, Stage1Module) else "stage2"
    (folder / "config.yaml").write_text(yaml.safe_dump({"stage": stage, **dict(module.hparams)}, sort_keys=False))
    vlm = _vlm(module)
    if vlm.lora_rank > 0:
        vlm.model.peft_config["default"].save_pretrained(folder / "adapter")
        adapter = {k: v.contiguous() for k, v in get_peft_model_state_dict(vlm.model).items()}
        save_file(adapter, folder / "adapter" / "adapter_model.safetensors")
    save_file(_trained_tensors(module), folder / "trainable.safetensors")
    vlm.tokenizer.save_pretrained(folder / "tokenizer")
    return folder


def merge_lora(model: nn.Module) -> int:
    """Fold every LoRA layer into its base layer and put the base layer back in its place; returns how many."""
    from peft.tuners.lora.layer import LoraLayer

    merged = 0
    for name, layer in list(model.named_modules()):
        if isinstance(layer, LoraLayer):
            layer.merge()
            parent_name, _, child = name.rpartition(".")
            setattr(model.get_submodule(parent_name) if parent_name else model, child, layer.get_base_layer())
            merged += 1
    return merged


def export_merged(module, folder: str | Path) -> Path:
    """A self-contained folder: the adapter folded into the weights, every tensor saved, ``lora_rank: 0``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    merge_lora(_vlm(module).model)
    hparams = dict(module.hparams)
    hparams["model_config"] = {**hparams["model_config"], "vlm": {**hparams["model_config"]["vlm"], "lora_rank": 0}}
    stage = "stage1" if isinstance(module, Stage1Module) else "stage2"
    (folder / "config.yaml").write_text(yaml.safe_dump({"stage": stage, **hparams, "merged": True}, sort_keys=False))
    state = {k: v.detach().clone().contiguous() for k, v in module.state_dict().items()}  # clones: tied weights
    save_file(state, folder / "merged.safetensors")
    _vlm(module).tokenizer.save_pretrained(folder / "tokenizer")
    return folder


def load_export(folder: str | Path):
    """Rebuild a module from an export folder (small or merged) and load its tensors."""
    from peft import set_peft_model_state_dict

    folder = Path(folder)
    config = yaml.safe_load((folder / "config.yaml").read_text())
    module = STAGES[config["stage"]](config["model_config"], config["grid"], config["optim"])
    if config.get("merged"):
        module.load_state_dict(load_file(folder / "merged.safetensors"))
        return module.eval()
    vlm = _vlm(module)
    if (folder / "adapter").is_dir():
        result = set_peft_model_state_dict(vlm.model, load_file(folder / "adapter" / "adapter_model.safetensors"))
        if result.unexpected_keys:
            raise ValueError(f"adapter keys not in the model: {result.unexpected_keys[:5]}")
    tensors = load_file(folder / "trainable.safetensors")
    state = module.state_dict()
    for name, value in tensors.items():
        if name.endswith("::row_ids"):
            continue
        if name.endswith("::rows"):
            base = name.removesuffix("::rows")
            state[base][tensors[f"{base}::row_ids"]] = value
        elif name not in state:
            raise ValueError(f"{folder}: tensor {name} is not part of the rebuilt model")
        else:
            state[name] = value
    module.load_state_dict(state)
    return module.eval()

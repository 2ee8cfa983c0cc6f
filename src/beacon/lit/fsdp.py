"""The FSDP wrapping policy of ``conf/trainer/fsdp.yaml``: every transformer block its own FSDP unit."""

from __future__ import annotations

from collections.abc import Callable

from torch import nn


def transformer_block_policy() -> Callable[[nn.Module, bool, int], bool]:
    """An auto-wrap policy (torch's ``fn(module, recurse, nonwrapped_numel)``) that wraps each transformers layer
    — every ``GradientCheckpointingLayer``: InternVL's vision blocks and the language model's decoder blocks — as
    one unit, and everything else with the root."""
    from transformers.modeling_layers import GradientCheckpointingLayer

    def policy(module: nn.Module, recurse: bool, nonwrapped_numel: int) -> bool:
        return True if recurse else isinstance(module, GradientCheckpointingLayer)

    return policy

"""The multi-device trainer configs compose into Lightning strategies; FSDP wraps each transformer block."""

from __future__ import annotations

from hydra.utils import instantiate
from lightning.pytorch.strategies import DDPStrategy, FSDPStrategy
from torch import nn
from transformers import Qwen2Config
from transformers.models.qwen2.modeling_qwen2 import Qwen2DecoderLayer

from beacon.config import compose


def test_ddp_config() -> None:
    cfg = compose(["trainer=ddp"])
    trainer = instantiate(cfg.trainer, logger=False, enable_checkpointing=False)  # launches nothing before fit
    assert isinstance(trainer.strategy, DDPStrategy) and trainer.num_devices == 2
    assert trainer.strategy.process_group_backend == "gloo" or trainer.strategy._get_process_group_backend() == "gloo"


def test_fsdp_config_wraps_transformer_blocks_only() -> None:
    cfg = compose(["trainer=fsdp"])
    strategy = instantiate(cfg.trainer.strategy)
    assert isinstance(strategy, FSDPStrategy) and cfg.trainer.accelerator == "gpu"
    policy = strategy.kwargs["auto_wrap_policy"]
    block = Qwen2DecoderLayer(Qwen2Config(hidden_size=16, intermediate_size=32, num_attention_heads=2), 0)
    assert policy(block, recurse=False, nonwrapped_numel=0)
    assert not policy(nn.Linear(4, 4), recurse=False, nonwrapped_numel=0)
    assert policy(nn.Linear(4, 4), recurse=True, nonwrapped_numel=0)

# Lightning FSDP for a VLM too large to replicate per GPU (the paper's InternVL2-8B and up): parameters, gradients
# and optimiser state sharded across GPUs, each transformer block wrapped. GPUs only. See docs/configs.md.
defaults:
  - default

accelerator: gpu
devices: -1
precision: bf16-mixed
strategy:
  _target_: lightning.pytorch.strategies.FSDPStrategy
  sharding_strategy: FULL_SHARD
  # LoRA leaves most weights frozen: FSDP must allow frozen and trainable tensors in one flat parameter.
  use_orig_params: true
  auto_wrap_policy:
    _target_: beacon.lit.fsdp.transformer_block_policy
  state_dict_type: sharded

# A pretrained InternVL (-hf format) from a local folder, or a shipped one by name (tiny-vlm: the tiny foundation's,
# src/beacon/zoo/, sha256-checked); the paper's LoRA and freezing (docs/architecture.md, docs/foundation.md).
_target_: beacon.models.vlm.internvl_hf.InternVLHF
pretrained_path: ${paths.weights_dir}/InternVL2-2B-hf
vision_width: 1024            # InternViT-300M; must match the checkpoint (checked when loading)
lora_rank: 16
lora_alpha: 256
lora_dropout: 0.05
train_vision_tower: false
train_language_model: false
dtype: bfloat16
max_instruction_tokens: 64

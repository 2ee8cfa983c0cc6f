# A few-layer InternVL (transformers' native InternVLForConditionalGeneration), random init, procedural tokenizer.
_target_: beacon.models.vlm.tiny.TinyVLM
image_size: ${data.image_size}
patch_size: 14
vision_width: 128
vision_layers: 2
text_width: 256
text_layers: 2
heads: 4
lora_rank: 16
lora_alpha: 32
lora_dropout: 0.05
max_instruction_tokens: 48

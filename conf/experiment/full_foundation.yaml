# @package _global_
# BEACON as the paper trains it, on the tiny foundation (Stage 0, docs/foundation.md): the pretrained tiny VLM
# (src/beacon/zoo/tiny-vlm/, an InternVL -hf folder) frozen and adapted by LoRA r16 / α256 / p0.05, its projector,
# E3D and [NAV] trained in Stage 1 and Stage 2; the pretrained image encoder (src/beacon/zoo/tiny-image-encoder/)
# frozen as the paper freezes DINOv2; the BEV encoder and decoder from scratch at bev_lr_multiplier × the rate.
# Everything else is experiment=full, so the two at equal steps measure what the foundation changes.
defaults:
  - full
  - override /model/vlm: internvl_hf
  - override /model/image_branch: timm

experiment_name: full_foundation
model:
  vlm:
    pretrained_path: tiny-vlm
    vision_width: 128
    dtype: float32
    max_instruction_tokens: 48
  image_branch:
    weights: tiny-image-encoder

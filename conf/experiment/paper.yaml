# @package _global_
# The paper's scale (GPU): InternVL2-2B (-hf, local folder) with LoRA r16/α256, frozen ViT; DINOv2 ViT-S/14 image
# branch (local weights); 4 × 448² views; BEV 6.4 m @ 0.1 m (G = 128); batch 4, accumulation 2, bf16.
defaults:
  - full
  - override /model/vlm: internvl_hf
  - override /model/image_branch: dinov2_vits14

experiment_name: paper
data:
  image_size: 448
  grid:
    cell_m: 0.1

# @package _global_
# Table II: neither Stage 1 nor the 3D position encoding.
defaults:
  - override /model/pos3d: none
ablation_name: no_stage1_no_3dpe
stages: [stage2]

# @package _global_
# Table I's trained task-specific baseline: the same VLM without 3D PE or Stage 1, an MLP regressing the BEV point.
defaults:
  - full
  - override /model/pos3d: none
  - override /model/head: point_mlp
  - override /model/loss: point

experiment_name: vlm_point_head
stages: [stage2]

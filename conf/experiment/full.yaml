# @package _global_
# BEACON as in the paper (Table I, last row): Ego-Aligned VLM with 3D PE, Stage 1 then Stage 2, Geometry-Aware BEV
# encoder (image + geometry branches, learned gate), ConvFuser post-fusion decoder, heatmap head, region BCE.
# The components are the root defaults; this file names them explicitly so the row reads on its own.
defaults:
  - override /model/vlm: tiny
  - override /model/pos3d: mlp
  - override /model/image_branch: tiny_cnn
  - override /model/geometry_branch: second
  - override /model/gate: learned
  - override /model/fusion: convfuser
  - override /model/head: heatmap
  - override /model/loss: region_bce

experiment_name: full
stages: [stage1, stage2]

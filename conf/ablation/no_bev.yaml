# @package _global_
# Table III: neither BEV encoder nor BEV output — Ego-Aligned VLM + MLP point head (point loss).
defaults:
  - override /model/head: point_mlp
  - override /model/loss: point
ablation_name: no_bev

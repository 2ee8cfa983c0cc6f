# @package _global_
# Table III: no BEV output — F_NAV attends to F_BEV by cross-attention, then an MLP point head (point loss).
defaults:
  - override /model/head: point_xattn
  - override /model/loss: point
ablation_name: no_bev_output

# @package _global_
# Table III: no BEV encoder — an MLP heatmap head on F_NAV (the BEV encoder is then not built).
defaults:
  - override /model/head: mlp_heatmap
ablation_name: no_bev_encoder

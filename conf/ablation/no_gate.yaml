# @package _global_
# Table III: both branches, no gate: F_BEV = φ([F_img, M, F_geom]).
defaults:
  - override /model/gate: identity
ablation_name: no_gate

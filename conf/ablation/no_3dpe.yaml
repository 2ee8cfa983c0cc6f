# @package _global_
# Table II: no ego-centric 3D position encoding.
defaults:
  - override /model/pos3d: none
ablation_name: no_3dpe

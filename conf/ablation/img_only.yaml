# @package _global_
# Table III: image branch only (no geometry branch; without two sources there is nothing to gate).
defaults:
  - override /model/geometry_branch: none
  - override /model/gate: identity
ablation_name: img_only

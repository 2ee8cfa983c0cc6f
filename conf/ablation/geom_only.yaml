# @package _global_
# Table III: geometry branch only (no image branch; nothing to gate).
defaults:
  - override /model/image_branch: none
  - override /model/gate: identity
ablation_name: geom_only

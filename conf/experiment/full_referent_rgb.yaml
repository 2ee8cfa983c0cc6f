# @package _global_
# Beyond the paper: experiment=full_referent with a sharp referent match (model.fusion.match_scale 8, not
# 1/sqrt(64)) and the views' pixel colours lifted into F_BEV beside the tiny CNN's features
# (model.image_branch.raw_colour); the second model `make demo` trains. What it was measured to do:
# experiments/grounding/README.md.
defaults:
  - full_referent

experiment_name: full_referent_rgb
model:
  fusion:
    match_scale: 8.0
  image_branch:
    raw_colour: true

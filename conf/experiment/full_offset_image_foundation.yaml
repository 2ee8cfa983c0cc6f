# @package _global_
# Beyond the paper: experiment=full_guess_image_foundation with the target's offset from the first referent read off
# [NAV] and drawn at the located object for the decoder (model.fusion.offset_guess), supervised by the true offset
# (model.loss.offset_weight 1; src/beacon/models/loss/referent_offset.py), on the same schedule (Stage 2 2400 × 16).
# experiments/foundation/README.md has its numbers (questions 56 and 57).
defaults:
  - full_guess_image_foundation

experiment_name: full_offset_image_foundation
model:
  fusion:
    offset_guess: true
  loss:
    offset_weight: 1.0

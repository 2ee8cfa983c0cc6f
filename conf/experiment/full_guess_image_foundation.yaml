# @package _global_
# Beyond the paper: experiment=full_guess with the tiny foundation's frozen image encoder (model/image_branch=timm,
# src/beacon/zoo/tiny-image-encoder/, as in experiment=full_image_foundation) in place of the tiny CNN and its lifted
# pixel colours, on twice full_guess's Stage-2 steps (2400 × 16: Stage 1 + Stage 2 took 46.5 minutes alone on the
# two CPU cores of one session); with the offset from the found object it is experiment=full_offset_image_foundation.
# experiments/foundation/README.md has its numbers and that timing (question 18). It is built on full_referent, not
# on full_guess, because full_guess's tiny-CNN option raw_colour cannot be removed in a config file; the rest of
# full_guess is repeated below (tests/models/test_composed.py checks that the two agree).
defaults:
  - full_referent
  - override /model/image_branch: timm

experiment_name: full_guess_image_foundation
model:
  image_branch:
    weights: tiny-image-encoder
  fusion:
    match_scale: 8.0
    nav_guess: true
  loss:
    guess_weight: 1.0
optim:
  stage2: {max_steps: 2400, batch_size: 16, head_lr_multiplier: 1.0}
data:
  loader:
    observation_group: 4
train_images:
  every_n_steps: 0

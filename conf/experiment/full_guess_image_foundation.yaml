# @package _global_
# Beyond the paper: experiment=full_guess with the tiny foundation's frozen image encoder (model/image_branch=timm,
# src/beacon/zoo/tiny-image-encoder/, as in experiment=full_image_foundation) in place of the tiny CNN and its lifted
# pixel colours, on twice full_guess's Stage-2 steps (2400 × 16: about an hour alone on two CPU cores). The model
# that meets most of issue 21's targets; experiments/foundation/README.md has its numbers.
defaults:
  - full_guess
  - override /model/image_branch: timm

experiment_name: full_guess_image_foundation
model:
  image_branch:
    weights: tiny-image-encoder
optim:
  stage2: {max_steps: 2400}

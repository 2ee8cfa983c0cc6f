# @package _global_
# Beyond the paper: experiment=full_referent_rgb with a guess of the target's cell read off [NAV] alone, drawn as
# one more referent and supervised by the target (model.fusion.nav_guess, model.loss.guess_weight), the head at the
# VLM's rate (optim.stage2.head_lr_multiplier 1; the BEV encoder stays at 5×), on the schedule it was measured at:
# Stage 2 1200 steps at batch 16 with 4 instructions per observation in a batch (about 30 minutes alone on two CPU
# cores, beyond the make-demo budget). experiments/foundation/README.md has its numbers.
defaults:
  - full_referent_rgb

experiment_name: full_guess
model:
  fusion:
    nav_guess: true
  loss:
    guess_weight: 1.0
optim:
  stage2: {max_steps: 1200, batch_size: 16, head_lr_multiplier: 1.0}
data:
  loader:
    observation_group: 4
train_images:
  every_n_steps: 0

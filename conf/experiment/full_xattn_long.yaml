# @package _global_
# experiment=full_xattn on a longer Stage-2 schedule (1600 steps at batch 16, about two epochs of the embedded
# train split). About 40 minutes on two CPU cores: beyond the make-demo budget. experiments/grounding/README.md
# has its numbers.
defaults:
  - full_xattn

experiment_name: full_xattn_long
optim:
  stage2: {max_steps: 1600, batch_size: 16, warmup_steps: 50}

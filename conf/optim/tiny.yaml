# Tiny preset on 2 CPU cores: from-scratch models need a far larger learning rate than LoRA on a pretrained VLM.
# Steps are optimiser steps; batch_size per step (accumulate_grad_batches multiplies it).
stage1:
  lr: 5.0e-4
  weight_decay: 0.01
  warmup_steps: 20
  max_steps: 150
  batch_size: 16
  # How the answers are written (beacon.data.stage1.FORMS): "paper", the paper's template ("Move towards the
  # FrontLeft region with a small step."), or "direction_first" ("FrontLeft region with a small step."), beyond the
  # paper: the position of [NAV] then predicts the direction itself (experiments/foundation/README.md, question 35).
  answer_form: paper
stage2:
  lr: 5.0e-4
  bev_lr_multiplier: 5.0
  head_lr_multiplier: null   # null: the head (the post-fusion decoder) at bev_lr_multiplier too; a number: its own
  weight_decay: 0.01
  warmup_steps: 20
  max_steps: 150
  batch_size: 8

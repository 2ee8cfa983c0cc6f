# The paper (§V-D): one epoch per stage, AdamW; Stage 1 lr 3e-5; Stage 2 base lr 2e-5 with a 5× multiplier for the
# BEV encoder and the post-fusion decoder; batch 4 with gradient accumulation 2 (set trainer.accumulate_grad_batches=2).
stage1:
  lr: 3.0e-5
  weight_decay: 0.0
  warmup_steps: 100
  max_steps: -1          # -1: one epoch
  batch_size: 4
  # How the answers are written (beacon.data.stage1.FORMS): "paper", the paper's template ("Move towards the
  # FrontLeft region with a small step."), or "direction_first" ("FrontLeft region with a small step."), beyond the
  # paper: the position of [NAV] then predicts the direction itself (experiments/foundation/README.md, question 35).
  answer_form: paper
stage2:
  lr: 2.0e-5
  bev_lr_multiplier: 5.0
  head_lr_multiplier: null   # null: the head (the post-fusion decoder) at bev_lr_multiplier too; a number: its own
  weight_decay: 0.0
  warmup_steps: 100
  max_steps: -1
  batch_size: 4

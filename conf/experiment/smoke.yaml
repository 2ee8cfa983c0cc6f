# @package _global_
# A few steps of both stages on a tiny dataset, then evaluation: the end-to-end check of `make test` (< 1 minute).
defaults:
  - full

experiment_name: smoke
data:
  root: ${paths.data_dir}/smoke
  train_size: 32
  val_size: 12
  loader:
    num_workers: 0
optim:
  stage1: {max_steps: 2, batch_size: 4, warmup_steps: 1}
  stage2: {max_steps: 2, batch_size: 4, warmup_steps: 1}
# no Stage-2 heatmap pictures: tests/lit/test_train_smoke.py turns them on in the one run it checks them in
train_images:
  every_n_steps: 0
trainer:
  enable_progress_bar: false
  log_every_n_steps: 1

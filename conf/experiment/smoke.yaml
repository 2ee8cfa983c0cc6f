# @package _global_
# A few steps of both stages of a narrow `full` on a tiny dataset, then evaluation: the end-to-end check of
# `make test` (< 1 minute).
defaults:
  - full

experiment_name: smoke
data:
  root: ${paths.data_dir}/smoke
  train_size: 32
  val_size: 12
  grid: {cell_m: 0.4}   # G = 32 over the same 12.8 m
  loader:
    num_workers: 0
optim:
  stage1: {max_steps: 2, batch_size: 4, warmup_steps: 1}
  stage2: {max_steps: 2, batch_size: 4, warmup_steps: 1}
# The components of `full` at a fraction of their widths (and, above, a quarter of its BEV cells): every test
# that trains it checks wiring, resuming, determinism or the files a run writes, none its accuracy.
model:
  vlm: {vision_width: 32, vision_layers: 1, text_width: 64, text_layers: 1, heads: 2}
  geometry_branch: {out_channels: 32}
  gate: {out_channels: 32}
  fusion: {nav_channels: 16, fused_channels: 32}
# no Stage-2 heatmap pictures: tests/lit/test_train_smoke.py turns them on in the one run it checks them in
train_images:
  every_n_steps: 0
trainer:
  enable_progress_bar: false
  log_every_n_steps: 1

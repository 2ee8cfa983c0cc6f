# Root config: `python -m beacon.<entry point>` composes this. Each group is a folder under conf/, each option
# a file. `experiment=NAME` picks a whole setup (conf/experiment/NAME.yaml); `+ablation=NAME` changes exactly
# one thing of it (conf/ablation/NAME.yaml). See docs/configs.md.
defaults:
  - paths: default
  - hydra: default
  - trainer: default
  - logger: csv
  - optim: tiny
  - data: procedural
  - model/scatter: torch
  - model/vlm: tiny
  - model/pos3d: mlp
  - model/image_branch: tiny_cnn
  - model/geometry_branch: second
  - model/gate: learned
  - model/fusion: convfuser
  - model/head: heatmap
  - model/loss: region_bce
  - _self_
  - optional experiment: null

# Names the run folders: runs/<date>/<time>-<run_name> and, in a sweep, multirun/<date>/<time>/<run_name>.
experiment_name: base
ablation_name: none
seed: 0
# Training stages in order (stage1: instruction tuning with the LM loss; stage2: affordance prediction).
stages: [stage1, stage2]
# `ckpt_path=last` resumes each stage from <run>/<stage>/checkpoints/last.ckpt when it exists (use it with the
# run's folder: hydra.run.dir=...); a finished stage then ends at once.
ckpt_path: null
# A job about to train Stage 1 reuses the finished Stage 1 of a sibling job folder (the other jobs of its sweep) when
# everything Stage 1 computes from is the same, down to the commit and thread count (beacon.lit.stage1_reuse;
# docs/reliability.md). false: always train it.
stage1_reuse: true
# Checkpoints: <stage>/checkpoints/last.ckpt (written atomically) every N optimiser steps and at the end of a stage;
# each records where in the data it was taken, so a killed run resumes exactly (docs/reliability.md). 0: at the end only.
checkpoint:
  every_n_steps: 25
# Stage-2 heatmap pictures of a few fixed val samples (half occluded), at the start, every N optimiser steps and at
# the end: <run>/stage2/images/step_<N>.png, and to TensorBoard / wandb when that is the logger. 0 turns them off.
train_images:
  every_n_steps: 50
  samples: 4
run_name: ${experiment_name}-${ablation_name}-s${seed}

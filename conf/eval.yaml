# python -m beacon.eval (src/beacon/eval.py): a Stage-2 checkpoint, or a baseline, evaluated on a split.
defaults:
  - paths: default
  - data: procedural   # a checkpoint is evaluated on its run's data unless data= or data.root= is given
  - baseline: null     # baseline=NAME (conf/baseline/): score that baseline instead of a checkpoint
  - hydra: command
  - _self_

ckpt: null   # the Stage-2 checkpoint, e.g. runs/<run>/stage2/checkpoints/last.ckpt
split: val
out: null    # the output folder (default: eval_<split>/ in the checkpoint's run folder; runs/baselines/<name>/)
hydra:
  job:
    name: eval

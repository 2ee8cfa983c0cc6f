# python -m beacon.viz.predictions (src/beacon/viz/predictions.py): a checkpoint's predictions as pictures.
defaults:
  - paths: default
  - data: procedural   # the checkpoint's run's data unless data= or data.root= is given
  - hydra: command
  - _self_

ckpt: null   # the Stage-2 checkpoint
n: 16        # pictures: a third best, a third around the median, a third worst
split: val
limit: 0     # predict the split's first `limit` samples (0: all)
out: null    # the output folder (default: predictions/ in the checkpoint's run folder)
hydra:
  job:
    name: viz.predictions

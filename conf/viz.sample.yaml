# python -m beacon.viz.sample (src/beacon/viz/sample.py): one sample of the dataset at data.root as a picture.
defaults:
  - paths: default
  - data: procedural
  - hydra: command
  - _self_

index: 0
split: train
out: null   # the picture's file (default: <data.root>/viz/<split>-<index>.png)
hydra:
  job:
    name: viz.sample

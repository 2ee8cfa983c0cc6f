# python -m beacon.data.stats (src/beacon/data/stats.py): what the dataset at data.root contains.
defaults:
  - paths: default
  - data: procedural
  - hydra: command
  - _self_

figure: null   # the figure's file (default: <data.root>/stats.png)
hydra:
  job:
    name: data.stats

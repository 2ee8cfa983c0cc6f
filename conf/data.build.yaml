# python -m beacon.data.build (src/beacon/data/build.py): build the dataset of the data config into data.root.
defaults:
  - paths: default
  - data: procedural
  - hydra: command
  - _self_

hydra:
  job:
    name: data.build

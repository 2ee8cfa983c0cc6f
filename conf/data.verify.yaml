# python -m beacon.data.verify (src/beacon/data/verify.py): the dataset at data.root against its manifest.
defaults:
  - paths: default
  - data: procedural
  - hydra: command
  - _self_

hydra:
  job:
    name: data.verify

# python -m beacon.inspect (src/beacon/inspect.py): what the root config composes, per component.
defaults:
  - config
  - override hydra: command
  - _self_

json: false   # true: the report as JSON
hydra:
  job:
    name: inspect

# python -m beacon.export (src/beacon/export.py): the small export of a trained stage.
defaults:
  - hydra: command
  - _self_

ckpt: null     # a Stage-1 or Stage-2 checkpoint
merge: false   # true: fold the LoRA adapter into the weights, a self-contained folder
out: null      # the output folder (default: export/ or export_merged/ in the checkpoint's stage folder)
hydra:
  job:
    name: export

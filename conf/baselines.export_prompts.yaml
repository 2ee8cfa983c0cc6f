# python -m beacon.baselines.export_prompts (src/beacon/baselines/export_prompts.py): images and prompts for an
# external image-space model.
defaults:
  - paths: default
  - data: procedural
  - hydra: command
  - _self_

split: val
mode: oracle_view   # or all_views
n: 0                # the split's first n samples (0: all)
out: null           # the output folder (default: <paths.runs_dir>/prompts/<split>-<mode>/)
hydra:
  job:
    name: baselines.export_prompts

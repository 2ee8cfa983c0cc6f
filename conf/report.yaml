# python -m beacon.report (src/beacon/report.py): a sweep's jobs as the paper's Tables I-III.
defaults:
  - hydra: command
  - _self_

dir: null   # the sweep folder (required)
out: null   # the output folder (default: dir)
hydra:
  job:
    name: report

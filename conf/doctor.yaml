# python -m beacon.doctor (src/beacon/doctor.py): versions, backends, accelerators, offline flags and these paths.
defaults:
  - paths: default
  - hydra: command
  - _self_

hydra:
  job:
    name: doctor

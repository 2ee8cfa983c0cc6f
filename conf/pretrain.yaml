# python -m beacon.pretrain (src/beacon/pretrain.py): Stage 0, pretraining the tiny foundation on the embedded world
# (docs/foundation.md). pretrain=NAME (conf/pretrain/) picks what is pretrained; ship=NAME also writes the result
# and its model card into the package's zoo, src/beacon/zoo/NAME/ in a checkout (what `make foundation` does).
defaults:
  - paths: default
  - data: procedural   # the probe's test set renders this dataset's val scenes (its simulator seed and image size)
  - trainer: default
  - logger: csv
  - pretrain: image_encoder
  - hydra: default
  - _self_

seed: 0
run_name: pretrain-${pretrain.name}-s${seed}
# `ckpt_path=last` resumes from <run>/pretrain/checkpoints/last.ckpt (with the run's hydra.run.dir), as beacon.train.
ckpt_path: null
checkpoint:
  every_n_steps: 100
ship: null
workers: 2   # processes rendering the sets (cached under paths.data_dir/pretrain/ once rendered)

paths:
  root_dir: .
  data_dir: ./data
  runs_dir: ./runs
  multirun_dir: ./multirun
  weights_dir: ./weights
data:
  root: ./data/procedural
  simulator: procedural
  seed: 0
  train_size: 12000
  val_size: 1200
  train_scenes: 200
  val_scenes: 40
  samples_per_scene: 30
  instructions_per_observation: 6
  num_views: 4
  image_size: 112
  hfov_deg: 90.0
  camera_height_m: 1.25
  grid:
    _target_: beacon.geometry.BEVGrid
    extent_m: 6.4
    cell_m: 0.2
  region_source: estimate
  region_radius_m: 1.0
  window_image_size: 24
  num_workers: 2
  chunk_bytes: 64MB
  overwrite: false
  loader:
    batch_size: 16
    num_workers: 1
    build_if_missing: true
    observation_group: 1
trainer:
  _target_: lightning.Trainer
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_epochs: -1
  accumulate_grad_batches: 1
  gradient_clip_val: null
  deterministic: false
  detect_anomaly: false
  log_every_n_steps: 10
  enable_progress_bar: true
logger:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: ./runs
  name: logs
  version: ''
pretrain:
  name: image_encoder
  kind: image_encoder
  encoder:
    model_name: resnet10t
    out_indices:
    - 1
    - 2
    - 3
    channels: 64
  train_set:
    split: pretrain
    scenes: 150
    poses_per_scene: 16
    seed: 0
    image_size: 112
  loss:
    category_balance: 1.0
  optim:
    lr: 0.002
    weight_decay: 0.0001
    warmup_steps: 30
    max_steps: 600
    batch_size: 32
  curve_every_n_steps: 100
  probe:
    train_set:
      split: pretrain
      first_scene: 150
      scenes: 20
      poses_per_scene: 10
      seed: 0
      image_size: 112
    test_set:
      split: val
      scenes: 40
      poses_per_scene: 5
      seed: 0
      image_size: 112
    steps: 300
    max_train_pixels: 200000
seed: 0
run_name: pretrain-image_encoder-s0
ckpt_path: null
checkpoint:
  every_n_steps: 100
ship: null
workers: 2

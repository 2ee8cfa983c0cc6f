paths:
  root_dir: .
  data_dir: ./data
  runs_dir: ./runs
  multirun_dir: ./multirun
  weights_dir: ./weights
trainer:
  _target_: lightning.Trainer
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_epochs: -1
  accumulate_grad_batches: 1
  gradient_clip_val: null
  deterministic: true
  detect_anomaly: false
  log_every_n_steps: 10
  enable_progress_bar: true
logger:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: ./runs
  name: logs
  version: ''
optim:
  stage1:
    lr: 0.0005
    weight_decay: 0.01
    warmup_steps: 20
    max_steps: 150
    batch_size: 16
    answer_form: paper
  stage2:
    lr: 0.0005
    bev_lr_multiplier: 5.0
    head_lr_multiplier: 1.0
    weight_decay: 0.01
    warmup_steps: 20
    max_steps: 2400
    batch_size: 16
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
    observation_group: 4
model:
  scatter:
    _target_: beacon.geometry.scatter.TorchScatter
  vlm:
    _target_: beacon.models.vlm.tiny.TinyVLM
    image_size: 112
    patch_size: 14
    vision_width: 128
    vision_layers: 2
    text_width: 256
    text_layers: 2
    heads: 4
    lora_rank: 16
    lora_alpha: 32
    lora_dropout: 0.05
    max_instruction_tokens: 48
  pos3d:
    _target_: beacon.models.pos3d.mlp.MLPPositionEncoding3D
    width: 128
    hidden: 256
    scale_m: 6.4
    init_gain: 0.01
  image_branch:
    _target_: beacon.models.image_branch.timm.TimmImageBranch
    grid_extent_m: 6.4
    grid_cell_m: 0.2
    model_name: resnet10t
    weights: tiny-image-encoder
    out_indices:
    - 1
    - 2
    - 3
    encoder_channels: 64
    out_channels: 32
    freeze: true
    z_min: -0.1
    z_max: 2.0
    feature_cache_mb: 3072
    raw_colour: false
  geometry_branch:
    _target_: beacon.models.geometry_branch.second.SECONDGeometryBranch
    grid_extent_m: 6.4
    grid_cell_m: 0.2
    out_channels: 64
    z_min: -0.1
    z_max: 2.3
    z_bins: 8
    base_channels: 4
  gate:
    _target_: beacon.models.gate.learned.LearnedGate
    out_channels: 64
  fusion:
    _target_: beacon.models.fusion.referent.ReferentFusion
    work_size: 32
    channels: 64
    referents: 2
    nav_channels: 16
    nav_start_size: 8
    dilations:
    - 1
    - 2
    - 4
    - 1
    match_scale: 8.0
    nav_guess: true
    guess_from: nav
    name_referent: true
    name_from: nav
    name_keys: true
    offset_guess: true
    offset_sigma_m: 0.5
    pool_heads: 4
    nav_reference: true
    cell_kernel: 3
  head:
    _target_: beacon.models.head.heatmap.HeatmapHead
  loss:
    _target_: beacon.models.loss.region_bce.RegionBCELoss
    pos_weight: 10.0
    referent_weight: 1.0
    referent_sigma_m: 0.4
    guess_weight: 1.0
    naming_weight: 0.1
    offset_weight: 1.0
    key_naming_weight: 1.0
experiment_name: full_named_image_foundation
ablation_name: none
seed: 0
stages:
- stage1
- stage2
ckpt_path: null
stage1_reuse: true
checkpoint:
  every_n_steps: 25
train_images:
  every_n_steps: 0
  samples: 4
run_name: full_named_image_foundation-none-s0

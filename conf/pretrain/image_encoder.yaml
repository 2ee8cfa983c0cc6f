# The tiny image encoder, DINOv2's stand-in: a timm CNN's stride-4/8/16 maps fused at stride 4, pretrained on what
# every pixel shows (floor, wall, ceiling, pedestrian or a furniture category) and its colour name, on renders of
# scenes of their own (split "pretrain", never the benchmark's). Loaded by model/image_branch=timm.
name: image_encoder
kind: image_encoder
encoder:
  model_name: resnet10t
  out_indices: [1, 2, 3]
  channels: 64
train_set:           # 150 scenes × 16 poses × 4 views = 9 600 images
  split: pretrain
  scenes: 150
  poses_per_scene: 16
  seed: ${seed}
  image_size: ${data.image_size}
loss:
  # > 0: the category cross-entropy weighs each class by (its share of the training pixels)^(-power), so that the
  # furniture categories count against walls, floor and ceiling; 0: plain cross-entropy (the shipped encoder's).
  category_balance: 0.0
optim:
  lr: 2.0e-3
  weight_decay: 1.0e-4
  warmup_steps: 30
  max_steps: 600
  batch_size: 32
# Every N steps the heads are scored on the probe's test set (the learning curve in metrics.json); 0: at the end.
curve_every_n_steps: 100
probe:
  train_set:         # pretrain scenes the encoder never saw
    split: pretrain
    first_scene: ${pretrain.train_set.scenes}
    scenes: 20
    poses_per_scene: 10
    seed: ${seed}
    image_size: ${data.image_size}
  test_set:          # the benchmark's val scenes
    split: val
    scenes: ${data.val_scenes}
    poses_per_scene: 5
    seed: ${data.seed}
    image_size: ${data.image_size}
  steps: 300
  max_train_pixels: 200000

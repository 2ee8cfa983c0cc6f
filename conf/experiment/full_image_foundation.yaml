# @package _global_
# BEACON with the tiny foundation's image encoder in place of the tiny CNN (Stage 0, docs/foundation.md): the
# pretrained resnet10t encoder of src/beacon/zoo/tiny-image-encoder/ (sha256-checked), frozen as the paper freezes
# DINOv2, its features projected and lifted. Everything else is experiment=full, so the two at equal steps measure
# what the pretrained image encoder changes (experiments/foundation/README.md).
defaults:
  - full
  - override /model/image_branch: timm

experiment_name: full_image_foundation
model:
  image_branch:
    weights: tiny-image-encoder

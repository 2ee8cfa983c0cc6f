# @package _global_
# The paper's decoder with BEVFusion's BEV backbone: `experiment=full` with fusion=convfuser_second (ConvFuser, then
# SECOND (strides 1, 2) + SECONDFPN, then the segmentation head; src/beacon/models/fusion/convfuser_second.py).
# Still the paper's architecture (ConvFuser fusion, [NAV] only); a deeper decoder than the tiny preset's default.
defaults:
  - full
  - override /model/fusion: convfuser_second

experiment_name: full_second

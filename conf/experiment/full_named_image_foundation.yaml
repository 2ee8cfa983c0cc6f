# @package _global_
# Beyond the paper: experiment=full_offset_image_foundation with the referred object's words asked for on both sides
# of the referent match (src/beacon/models/fusion/referent.py): [NAV] names the first referred object's category and
# colour (name_referent, loss.naming_weight 0.1), four heads pool each reference vector (pool_heads), each reference
# vector gets a linear map of LayerNorm(F_NAV) added (nav_reference), and every cell's key names the object at its
# cell (name_keys, loss.key_naming_weight 1), each cell read by a 3 × 3 encoder (cell_kernel); the same schedule
# (Stage 2 2400 × 16).
# experiments/foundation/README.md has its numbers (questions 61–70).
defaults:
  - full_offset_image_foundation

experiment_name: full_named_image_foundation
model:
  fusion:
    name_referent: true
    pool_heads: 4
    nav_reference: true
    name_keys: true
    cell_kernel: 3
  loss:
    naming_weight: 0.1
    key_naming_weight: 1.0

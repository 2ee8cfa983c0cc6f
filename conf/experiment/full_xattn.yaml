# @package _global_
# Beyond the paper: BEACON with the instruction-conditioned fusion (every BEV cell attends to the instruction's
# token states; src/beacon/models/fusion/xattn.py) in place of the ConvFuser decoder. Everything else
# is `experiment=full`. Its own row in every report; experiments/grounding/README.md says why it exists.
defaults:
  - full
  - override /model/fusion: xattn

experiment_name: full_xattn

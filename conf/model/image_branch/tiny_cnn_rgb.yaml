# Beyond the paper: tiny_cnn with the views' pixel colours lifted into F_BEV beside its features: the last 3 of its
# out_channels are each stride block's mean R, G, B, not learnt (experiments/grounding/README.md).
defaults:
  - tiny_cnn
  - _self_

raw_colour: true

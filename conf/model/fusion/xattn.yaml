# Beyond the paper: every BEV cell attends to the instruction's token states (and [NAV]) on a coarser working
# grid, a [NAV]-cell similarity map, dilated convolutions, bilinear upsampling to G. See
# src/beacon/models/fusion/xattn.py; bev_channels, nav_dim, grid_* are filled in by the model builder.
_target_: beacon.models.fusion.xattn.CrossAttentionFusion
work_size: 32
channels: 64
heads: 4
similarity_heads: 8
nav_channels: 16
nav_start_size: 8
dilations: [1, 2, 4, 1]

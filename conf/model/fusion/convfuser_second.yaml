# The paper's decoder with BEVFusion's BEV backbone between the fuser and the head: ConvFuser, then mmdet3d's
# SECOND (strides 1, 2) + SECONDFPN, then [Conv3x3-BN-ReLU]x2 and Conv1x1. BEVFusion's segmentation config has five
# layers per stage and 128 / 256 channels; the tiny preset keeps three layers per stage at 32 / 64 channels.
# bev_channels, nav_dim and grid_size are filled in by the model builder.
_target_: beacon.models.fusion.convfuser_second.ConvFuserSECONDDecoder
nav_channels: 32
fused_channels: 64
start_size: 8
normalize_bev: false      # BatchNorm F_BEV before the concatenation (both inputs at unit scale, as in BEVFusion)
out_channels: [32, 64]
layer_nums: [3, 3]
strides: [1, 2]
upsample_channels: [32, 32]

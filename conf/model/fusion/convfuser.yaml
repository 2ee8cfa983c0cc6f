# The paper's post-fusion decoder: NAV->BEV projection, BEVFusion's ConvFuser, convolutions to one logit per cell.
# bev_channels, nav_dim and grid_size are filled in by the model builder.
_target_: beacon.models.fusion.convfuser.ConvFuserDecoder
nav_channels: 32
fused_channels: 64
start_size: 8

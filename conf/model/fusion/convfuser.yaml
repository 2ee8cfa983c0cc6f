# The paper's post-fusion decoder: NAV->BEV projection, BEVFusion's ConvFuser, convolutions to one logit per cell.
# bev_channels, nav_dim and grid_size are filled in by the model builder.
_target_: beacon.models.fusion.convfuser.ConvFuserDecoder
nav_channels: 32
fused_channels: 64
start_size: 8
nav_guess: false          # beyond the paper: a guess of the target's cell read off [NAV], for loss.guess_weight only
guess_size: 32            # the guess's cells a side (must divide the grid size)
normalize_bev: false      # BatchNorm F_BEV before the concatenation (both inputs at unit scale, as in BEVFusion)
fused_referent: false     # beyond the paper: the fused features locate the named object, for loss.referent_weight only
coordinates: false        # beyond the paper: the cells' coordinate channels (x, y, r, cos, sin) in the concatenation
name_referent: false      # beyond the paper: [NAV] names the first referred object's words, for loss.naming_weight only
# > 1: decode on a grid this many times coarser, logits upsampled to the label grid. 2 for the tiny presets
# (G = 64): the grouped Stage-2 step 0.60x stride 1's (0.32x the per-sample step), the metrics kept on two seeds
# (experiments/foundation/README.md, questions 22 and 25); experiment=paper sets 1, the paper's (and the class's).
work_stride: 2

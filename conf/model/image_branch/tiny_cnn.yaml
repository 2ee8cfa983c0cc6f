# The tiny preset's image branch: a three-layer strided CNN per view (stride 4), lifted to BEV with depth.
_target_: beacon.models.image_branch.tiny_cnn.TinyCNNImageBranch
grid_extent_m: ${data.grid.extent_m}
grid_cell_m: ${data.grid.cell_m}
out_channels: 32
feature_stride: 4
z_min: -0.1          # lifted points outside [z_min, z_max] metres above the floor are dropped
z_max: 2.0
# scatter_backend: filled in by the model builder from model/scatter (one backend for the whole model).
raw_colour: false    # true: the last 3 of out_channels are each block's mean R, G, B, not learnt (beyond the paper)

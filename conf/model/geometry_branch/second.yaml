# Voxelised depth through a dense SECOND-style 3D encoder (height-only strides), height collapsed to BEV.
# Tiny preset: base_channels 4 and 8 height bins (~0.1 s forward+backward of the 3D encoder at B=4, G=64 on two
# CPU cores). SECOND's own widths are base_channels 16 (16-32-64-64, output 128); use z_bins 16 with them.
_target_: beacon.models.geometry_branch.second.SECONDGeometryBranch
grid_extent_m: ${data.grid.extent_m}
grid_cell_m: ${data.grid.cell_m}
out_channels: 64
z_min: -0.1
z_max: 2.3
z_bins: 8
base_channels: 4
# scatter_backend: filled in by the model builder from model/scatter (one backend for the whole model).

# The embedded procedural dataset (tiny preset): four views of 112² and a 6.4 m grid at 0.2 m (G = 64).
root: ${paths.data_dir}/procedural
num_views: 4
image_size: 112
hfov_deg: 90.0
camera_height_m: 1.25
grid:
  _target_: beacon.geometry.BEVGrid
  extent_m: 6.4
  cell_m: 0.2

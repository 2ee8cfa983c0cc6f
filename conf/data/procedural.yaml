# The embedded procedural dataset (tiny preset): four views of 112², grid 6.4 m @ 0.2 m (G = 64).
# `python -m beacon.data.build` builds it; the DataModule builds it when missing. See docs/data.md.
root: ${paths.data_dir}/procedural
simulator: procedural
seed: 0
# Sizes are in samples (one per instruction); an observation carries up to instructions_per_observation.
train_size: 12000
val_size: 1200
train_scenes: 200
val_scenes: 40
samples_per_scene: 30          # fewer samples than scenes × this use fewer scenes
instructions_per_observation: 6
# Rendering
num_views: 4
image_size: 112
hfov_deg: 90.0
camera_height_m: 1.25
grid:
  _target_: beacon.geometry.BEVGrid
  extent_m: 6.4
  cell_m: 0.2
# Supervision: geodesic region of radius r around the target on a traversability estimate from depth rendered
# along a window of poses near the target ("estimate"), or on the simulator's map ("oracle").
region_source: estimate
region_radius_m: 1.0
window_image_size: 24
# Building
num_workers: 2
chunk_bytes: 64MB
overwrite: false
# Loading (the DataModule)
loader:
  batch_size: 16
  num_workers: 1
  build_if_missing: true
  # Training batches keep up to this many instructions of one observation together, and the model encodes each
  # observation's views once (docs/architecture.md); 1 shuffles the samples independently.
  observation_group: 1

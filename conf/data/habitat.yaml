# The paper's data: Matterport3D scenes in habitat-sim with Landmark-RxR sub-instructions (docs/habitat.md).
# Not exercised by CI (habitat-sim cannot be installed there). Every path must be given; nothing is downloaded.
defaults:
  - procedural
  - _self_

simulator: habitat
root: ${paths.data_dir}/habitat
image_size: 448
grid:
  extent_m: 6.4
  cell_m: 0.1
train_size: 75000
val_size: 12000
train_scenes: 61
val_scenes: 11
samples_per_scene: 1500
habitat:
  scenes_dir: ???          # folder with <scan>/<scan>.glb
  landmark_rxr: ???        # Landmark-RxR sub-instruction file (.json, .jsonl, optionally gzipped)
  connectivity_dir: ???    # Matterport3D connectivity folder with <scan>_connectivity.json
  train_scans: ???         # list of scan ids
  val_scans: ???           # list of scan ids, disjoint from train

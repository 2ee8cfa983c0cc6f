"""The Geometry-Aware BEV encoder (paper §IV-B): F_BEV from lifted image features, voxelised depth and free space.

- image branches (``image_branch``): dense per-view features lifted to the grid with depth (:mod:`.lift`);
  :mod:`.tiny_cnn` (the tiny preset) and :mod:`.dinov2` (the paper's frozen DINOv2 ViT-S/14);
- geometry branch (``geometry_branch``): :mod:`.second`, voxelised depth through a dense SECOND-style 3D encoder;
- gates (``gate``): :mod:`.learned_gate` (the paper's free-space gate) and :mod:`.identity_gate` (no gating);
- :mod:`.none`: the "off" branches of the ablations, recognised with :func:`~beacon.models.bev.none.is_off`;
- :class:`~beacon.models.bev.encoder.BEVEncoder`: the composition (free-space cue M, branches, gate).
"""

# The kinds these modules register under are defined there; importing it first makes every submodule importable
# on its own (e.g. by a config's _target_).
import beacon.models.kinds  # noqa: F401

# No 3D position encoding (the no_3dpe ablation).
_target_: beacon.models.vlm.pos3d_none.NoPositionEncoding3D

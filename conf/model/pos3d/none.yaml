# No 3D position encoding (the no_3dpe ablation).
_target_: beacon.models.pos3d.none.NoPositionEncoding3D

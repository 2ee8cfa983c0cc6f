# E3D: two-layer MLP of each patch's agent-frame position, added before pixel shuffle and the projector.
_target_: beacon.models.pos3d.mlp.MLPPositionEncoding3D
width: ${model.vlm.vision_width}
hidden: 256
scale_m: ${data.grid.extent_m}
init_gain: 0.01

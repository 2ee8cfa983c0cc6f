# The paper's free-space gate: G = σ(conv(M)), F_BEV = φ([(1−G)⊙F_img, M, G⊙F_geom]). Needs both branches on.
_target_: beacon.models.bev.learned_gate.LearnedGate
image_channels: ${oc.select:model.image_branch.out_channels,0}
geometry_channels: ${oc.select:model.geometry_branch.out_channels,0}
out_channels: 64

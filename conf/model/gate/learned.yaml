# The paper's free-space gate: G = σ(conv(M)), F_BEV = φ([(1−G)⊙F_img, M, G⊙F_geom]). Needs both branches on.
_target_: beacon.models.gate.learned.LearnedGate
# image_channels, geometry_channels: filled in by the model builder from the branches it built.
out_channels: 64

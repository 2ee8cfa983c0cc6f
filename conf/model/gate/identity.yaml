# No gating: F_BEV = φ([F_img, M, F_geom]) over the branches that are on (no_gate, img_only, geom_only).
_target_: beacon.models.gate.identity.IdentityGate
# image_channels, geometry_channels: filled in by the model builder from the branches it built.
out_channels: 64

# No gating: F_BEV = φ([F_img, M, F_geom]) over the branches that are on (no_gate, img_only, geom_only).
_target_: beacon.models.bev.identity_gate.IdentityGate
image_channels: ${oc.select:model.image_branch.out_channels,0}
geometry_channels: ${oc.select:model.geometry_branch.out_channels,0}
out_channels: 64

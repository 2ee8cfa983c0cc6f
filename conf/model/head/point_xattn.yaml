# F_NAV attends to the F_BEV cells, then an MLP regresses the point (no BEV output).
_target_: beacon.models.head.point_xattn.PointCrossAttentionHead
width: 128
heads: 4
hidden: 256

# Heatmap from F_NAV alone (no BEV encoder).
_target_: beacon.models.head.mlp_heatmap.MLPHeatmapHead
hidden: 512

# Heatmap from F_NAV alone (no BEV encoder).
_target_: beacon.models.heads.mlp_heatmap.MLPHeatmapHead
hidden: 512

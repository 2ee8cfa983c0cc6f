# BCE of every cell against the geodesic target region (heatmap heads).
_target_: beacon.models.losses.region_bce.RegionBCELoss
pos_weight: 10.0

# The post-fusion decoder's heatmap (full BEACON); target = argmax cell centre.
_target_: beacon.models.head.heatmap.HeatmapHead

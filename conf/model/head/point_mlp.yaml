# Regress the target point from F_NAV (VLM + point head).
_target_: beacon.models.head.point_mlp.PointMLPHead
hidden: 256

# Smooth-L1 on the regressed point (point heads).
_target_: beacon.models.losses.point.PointLoss
beta: 0.5

# Smooth-L1 on the regressed point (point heads).
_target_: beacon.models.loss.point.PointLoss
beta: 0.5

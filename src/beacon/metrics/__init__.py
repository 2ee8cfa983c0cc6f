"""Navigation metrics (docs/metrics.md): GeoAcc, EucAcc, SIR, GeoAcc_snap, with bootstrap confidence intervals."""

from beacon.metrics.navigation import THRESHOLDS, NavigationMetric, bootstrap_ci, score_points

__all__ = ["THRESHOLDS", "NavigationMetric", "bootstrap_ci", "score_points"]

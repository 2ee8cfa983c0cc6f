# BCE of every cell against the geodesic target region (heatmap heads).
_target_: beacon.models.loss.region_bce.RegionBCELoss
pos_weight: 10.0
# Beyond the paper, off: > 0 adds that times the cross-entropy of the fusion's referent distributions against the
# referred objects' centres (needs model/fusion=referent; see src/beacon/models/loss/referent_cross_entropy.py).
referent_weight: 0.0
referent_sigma_m: 0.4
# Beyond the paper, off: > 0 adds that times the same cross-entropy of the fusion's guess of the target
# (model.fusion.nav_guess) against the target's position.
guess_weight: 0.0
# Beyond the paper, off: > 0 adds that times the cross-entropy naming the first referred object's category and colour
# on the landmark samples, read off [NAV] or the reference vector (needs model.fusion.name_referent; see name_from).
naming_weight: 0.0
# Beyond the paper, off: > 0 adds that times the smooth-L1 of the fusion's offset of the target from the first
# referred object, in its agent→object frame (needs model.fusion.offset_guess;
# src/beacon/models/loss/referent_offset.py).
offset_weight: 0.0
# Beyond the paper, off: > 0 adds that times the same naming cross-entropy read off the fusion's key at the cell of
# the first referred object, on the landmark samples (needs model/fusion=referent with model.fusion.name_keys).
key_naming_weight: 0.0

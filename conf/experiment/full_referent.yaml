# @package _global_
# Beyond the paper: BEACON with fusion=referent (a softmax over the BEV cells locates the referred object, the
# target is decoded in its frame; src/beacon/models/fusion/referent.py), its referent distribution supervised by the
# referred objects' centres (model.loss.referent_weight; src/beacon/models/loss/referent_cross_entropy.py). Everything else is
# `experiment=full`. Its own row in every report; experiments/grounding/README.md says why it exists.
defaults:
  - full
  - override /model/fusion: referent

experiment_name: full_referent
model:
  loss:
    referent_weight: 1.0

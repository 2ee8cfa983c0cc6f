# @package _global_
# The root defaults under a name: every component as conf/config.yaml picks it. Later experiments
# (full, vlm_point_head, paper, ...) live beside this file and each sets its own experiment_name.
experiment_name: base

# The visible floor pixel closest to the target: the ceiling of image-space pointing (beacon.baselines.visible_floor_oracle).
name: visible_floor_oracle

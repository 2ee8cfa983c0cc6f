# The floor point straight ahead at the train split's median target distance (beacon.metrics.chance).
name: straight_ahead

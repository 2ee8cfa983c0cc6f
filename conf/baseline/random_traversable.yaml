# A uniformly random traversable cell of each sample's map (beacon.metrics.chance), seeded.
name: random_traversable
seed: 0

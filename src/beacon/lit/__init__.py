"""LightningModules for the two training stages."""

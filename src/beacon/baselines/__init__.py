"""Image-space pointing baselines and their zero-shot protocol (the paper's Table I), and reference predictors."""

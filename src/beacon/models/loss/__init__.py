"""Training objectives: region BCE (heatmaps), point regression, language modelling (Stage 1)."""

"""Heads: heatmaps (the decoder's map, or an MLP on F_NAV) and points (an MLP, or cross-attention to F_BEV)."""

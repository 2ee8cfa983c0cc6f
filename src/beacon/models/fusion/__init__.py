"""Post-fusion decoders: F_BEV and F_NAV to one logit per BEV cell."""

# Beyond the paper: the referred object(s) found by a softmax over the BEV cells, the target decoded in their
# frame (offsets along / across the agent→referent direction), FiLM by [NAV]. See
# src/beacon/models/fusion/referent.py; bev_channels, nav_dim, grid_* are filled in by the model builder.
_target_: beacon.models.fusion.referent.ReferentFusion
work_size: 32
channels: 64
referents: 2
nav_channels: 16
nav_start_size: 8
dilations: [1, 2, 4, 1]
match_scale: null         # the referent match's logit scale; null: 1/sqrt(channels). 8 learns faster in the probe
nav_guess: false          # a guess of the target's cell read off [NAV] (see guess_from), drawn as one more referent
guess_from: nav           # what the guess reads: nav, or nav_and_tokens (and the mean of the instruction's tokens)
name_referent: false      # name the first referred object's words, for loss.naming_weight only
name_from: nav            # what the naming reads: nav, or reference (the first reference vector, matched to the cells)
name_keys: false          # every cell's key names category and colour (loss.key_naming_weight: at the object)
offset_guess: false       # the target's offset from the first referent read off [NAV], drawn at it (loss.offset_weight)
offset_sigma_m: 0.5       # the width of the Gaussian that draws the offset's point on the cells
pool_heads: 1             # attention heads pooling each reference vector from the tokens (each its share of channels)
nav_reference: false      # each reference vector plus Linear(LayerNorm(F_NAV)): [NAV]'s words, no attention
cell_kernel: 1            # the cell encoder's side: 3 reads each cell's neighbours (an object's faces)

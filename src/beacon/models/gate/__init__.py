"""Gates (``model/gate``): mix the BEV sources under the free-space cue and project them to F_BEV.
:mod:`.learned` (the paper's free-space gate), :mod:`.identity` (no gating).
"""

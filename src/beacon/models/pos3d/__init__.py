"""Ego-centric 3D position encodings (``model/pos3d``) added to the vision patch tokens: :mod:`.mlp` (E3D),
:mod:`.none` (the no_3dpe ablation).
"""

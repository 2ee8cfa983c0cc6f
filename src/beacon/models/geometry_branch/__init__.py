"""Geometry branches (``model/geometry_branch``): voxelised depth through a 3D encoder, height collapsed —
F_BEV^Geom. :mod:`.second` (dense SECOND-style), :mod:`.none` (off).
"""

# No geometry branch (the img_only ablation): F_BEV is built from the image branch and M only.
_target_: beacon.models.geometry_branch.none.OffGeometryBranch

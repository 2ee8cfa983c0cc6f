# No image branch (the geom_only ablation): F_BEV is built from M and the geometry branch only.
_target_: beacon.models.image_branch.none.OffImageBranch

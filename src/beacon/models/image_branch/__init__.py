"""Image branches (``model/image_branch``): dense per-view features lifted to the BEV grid with depth
(:mod:`.lift`) — F_BEV^Img. :mod:`.tiny_cnn` (the tiny preset), :mod:`.dinov2_vits14` (the paper's frozen
DINOv2 ViT-S/14), :mod:`.none` (off).
"""

# A pretrained timm image encoder's dense features (stride 4 for the default resnet10t), lifted to BEV with depth.
# weights: a folder of the shipped foundation (src/beacon/zoo/<name>/, sha256-checked: tiny-image-encoder is the
# tiny preset's, built by `make foundation`) or a LOCAL .safetensors file saved by beacon.pretrain; null = random
# init (warned). The architecture must match the file's (checked when loading).
_target_: beacon.models.image_branch.timm.TimmImageBranch
grid_extent_m: ${data.grid.extent_m}
grid_cell_m: ${data.grid.cell_m}
model_name: resnet10t
weights: null
out_indices: [1, 2, 3]
encoder_channels: 64
out_channels: 32
freeze: true         # the paper's setting for its pretrained image encoder (DINOv2)
z_min: -0.1          # lifted points outside [z_min, z_max] metres above the floor are dropped
z_max: 2.0
# A frozen encoder's features of recently seen views kept across steps (CPU only; forgotten when weights load): each
# view is encoded once, not once per visit. The default train split's views take about 2.5 GB. 0 turns it off.
feature_cache_mb: 3072
raw_colour: false    # true: the last 3 of out_channels are each block's mean R, G, B, not learnt (beyond the paper)
# scatter_backend: filled in by the model builder from model/scatter (one backend for the whole model).

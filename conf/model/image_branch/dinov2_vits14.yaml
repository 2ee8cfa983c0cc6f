# The paper's image branch: frozen DINOv2 ViT-S/14 patch features, a 1×1 conv, lifted to BEV with depth.
# weights_path is a LOCAL file (.safetensors or a torch.save'd state dict, timm or original DINOv2 keys), e.g.
# model.image_branch.weights_path=${paths.weights_dir}/dinov2_vits14.safetensors; null = random init (warned).
_target_: beacon.models.image_branch.dinov2_vits14.DINOv2ImageBranch
grid_extent_m: ${data.grid.extent_m}
grid_cell_m: ${data.grid.cell_m}
image_size: ${data.image_size}
out_channels: 32
weights_path: null
freeze: true
z_min: -0.1
z_max: 2.0
# scatter_backend: filled in by the model builder from model/scatter (one backend for the whole model).

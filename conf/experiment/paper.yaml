# @package _global_
# The paper's scale (§V-D, one GPU): InternVL2-2B (-hf, local folder) with LoRA r16/α256/p0.05 and a frozen ViT;
# the frozen DINOv2 ViT-S/14 image branch (local weights); 4 × 448² views; BEV 6.4 m @ 0.1 m (G = 128); one epoch
# per stage with the paper's optimiser (optim=paper: batch 4, Stage 1 lr 3e-5, Stage 2 2e-5 with 5× for the BEV
# encoder and decoder) and gradient accumulation 2, in bf16 on the accelerator. The weights are read from
# ${paths.weights_dir} (docs/reproducing_the_paper.md §3). The data stays a separate choice: data=habitat for the
# paper's Matterport3D + Landmark-RxR; the embedded default renders the procedural world at 448².
defaults:
  - full
  - override /model/vlm: internvl_hf
  - override /model/image_branch: dinov2_vits14
  - override /optim: paper

experiment_name: paper
data:
  image_size: 448
  grid:
    cell_m: 0.1
model:
  image_branch:
    weights_path: ${paths.weights_dir}/dinov2_vits14.safetensors
  fusion:
    work_stride: 1   # the paper's decoder works at the label grid (the tiny presets' 2: conf/model/fusion/convfuser.yaml)
trainer:
  accelerator: auto
  precision: bf16-mixed
  accumulate_grad_batches: 2

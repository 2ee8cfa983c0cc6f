"""GPU step benchmark (called by ``gpu.sh``): one Stage-2 forward + backward at the paper preset's shapes.

``experiment=paper``: 4 views of 448², BEV 6.4 m @ 0.1 m (G = 128), DINOv2 ViT-S/14 image branch, SECOND geometry
branch, ConvFuser + heatmap head, region BCE; batch 4 under bf16 autocast. Weights are random and nothing is read
from disk: the VLM is InternVL2-2B's architecture built from its published sizes (InternViT-300M-448px vision tower,
an InternLM2-1.8B-sized Qwen2 language model with its 92 553-token vocabulary) in bfloat16, with the preset's LoRA
and frozen parts, and the procedural tokenizer. Peak memory is ``torch.cuda.max_memory_allocated`` over the
warm-up and the timed steps. ``--device meta`` only builds the model on the meta device and counts its parameters
(a check that needs no GPU).

    python experiments/benchmarks/gpu_step.py                       # on a CUDA machine
    python experiments/benchmarks/gpu_step.py --device meta         # anywhere: build and count only
"""

from __future__ import annotations

import argparse
import sys

import torch
from benchmark_report import compose, machine_description, median_seconds, write_section
from omegaconf import OmegaConf
from torch import nn
from transformers import InternVLConfig, InternVLForConditionalGeneration, InternVLVisionConfig, Qwen2Config

from beacon.geometry import rig
from beacon.lit.stages import Stage2Module
from beacon.models.vlm.ego_aligned import EgoAlignedVLM
from beacon.models.vlm.internvl_hf import DTYPES
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, build_tokenizer

INTERNLM2_1_8B = dict(
    hidden_size=2048,
    num_hidden_layers=24,
    num_attention_heads=16,
    num_key_value_heads=8,
    intermediate_size=8192,
    vocab_size=92553,
    max_position_embeddings=32768,
    rope_theta=1e6,
    tie_word_embeddings=False,
)


class RandomInternVL2(EgoAlignedVLM):
    """InternVL2-2B's architecture with random weights; takes the preset's ``vlm`` keys (``pretrained_path`` is
    ignored). The vision tower is InternVLVisionConfig's default, which is InternViT-300M-448px."""

    def __init__(
        self,
        pos3d: nn.Module,
        pretrained_path: str,
        vision_width: int,
        lora_rank: int = 16,
        lora_alpha: int = 256,
        lora_dropout: float = 0.05,
        train_vision_tower: bool = False,
        train_language_model: bool = False,
        dtype: str = "bfloat16",
        max_instruction_tokens: int = 64,
    ) -> None:
        tokenizer = build_tokenizer()
        config = InternVLConfig(
            vision_config=InternVLVisionConfig(hidden_size=vision_width).to_dict(),
            text_config=Qwen2Config(**INTERNLM2_1_8B).to_dict(),
            image_token_id=tokenizer.convert_tokens_to_ids(IMAGE_TOKEN),
            downsample_ratio=0.5,
            tie_word_embeddings=False,
        )
        model = InternVLForConditionalGeneration(config).to(DTYPES[dtype])
        super().__init__(
            model,
            tokenizer,
            pos3d,
            lora_rank,
            lora_alpha,
            lora_dropout,
            train_vision_tower,
            train_language_model,
            max_instruction_tokens,
        )


def build(device: str):
    """The paper preset's Stage-2 module with the random InternVL2-2B, on ``device`` (built there when meta)."""
    cfg = compose(["experiment=paper"])
    model_config = OmegaConf.to_container(cfg.model, resolve=True)
    model_config["vlm"]["_target_"] = f"{__name__}.RandomInternVL2"
    grid = {"extent_m": float(cfg.data.grid.extent_m), "cell_m": float(cfg.data.grid.cell_m)}
    with torch.device("meta" if device == "meta" else "cpu"):
        module = Stage2Module(model_config, grid, dict(cfg.optim.stage2))
    return module.to(device), cfg


def synthetic_batch(batch: int, views: int, size: int, grid_size: int, device: str) -> dict:
    """rgb uint8 (B, V, 3, S, S), depth (B, V, S, S) a flat floor, rig intrinsics / cam_to_agent, region_mask and
    traversable (B, G, G), target_xy (B, 2), B instructions — on ``device``."""
    intrinsics, cam_to_agent = rig(views, size=(size, size))
    down = (torch.arange(size) + 0.5 - size / 2) / (size / 2)
    floor = torch.where(down > 0, 1.25 / down.clamp_min(1e-6), torch.zeros_like(down))
    region = torch.zeros(batch, grid_size, grid_size, dtype=torch.bool)
    region[:, grid_size // 2 : grid_size // 2 + 10, grid_size // 2 - 5 : grid_size // 2 + 5] = True
    tensors = {
        "rgb": torch.randint(0, 256, (batch, views, 3, size, size), dtype=torch.uint8),
        "depth": floor.view(1, 1, size, 1).expand(batch, views, size, size).contiguous(),
        "intrinsics": intrinsics.float().expand(batch, views, 3, 3).contiguous(),
        "cam_to_agent": cam_to_agent.float().expand(batch, views, 4, 4).contiguous(),
        "region_mask": region,
        "traversable": torch.ones(batch, grid_size, grid_size, dtype=torch.bool),
        "target_xy": torch.tensor([[1.0, 0.0]]).expand(batch, 2).contiguous(),
    }
    return {**{k: v.to(device) for k, v in tensors.items()}, "instruction": ["go behind the red sofa"] * batch}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="cuda", help="cuda (time it) or meta (build and count only)")
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write", help="markdown file whose gpu section is replaced with the results")
    args = parser.parse_args()
    if args.device != "meta" and not torch.cuda.is_available():
        sys.exit(f"gpu_step.py: --device {args.device} needs CUDA, and torch.cuda.is_available() is False")
    module, cfg = build(args.device)
    model = module.model.train()
    total = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    parameters = f"{total / 1e9:.2f} B parameters, {trainable / 1e6:.1f} M with requires_grad"
    if args.device == "meta":
        print(f"built the paper preset on the meta device: {parameters}; timing it needs CUDA")
        return
    views, size, grid_size = int(cfg.data.num_views), int(cfg.data.image_size), module.grid.size
    batch = synthetic_batch(args.batch_size, views, size, grid_size, args.device)

    def step() -> None:
        model.zero_grad(set_to_none=True)
        with torch.autocast("cuda", dtype=torch.bfloat16):
            loss = model.loss(model(batch).head, batch)
        loss.backward()
        torch.cuda.synchronize()

    torch.cuda.reset_peak_memory_stats()
    seconds = median_seconds(step, args.repeats)
    peak = torch.cuda.max_memory_allocated() / 2**30
    table = "\n".join(
        [
            "### Stage-2 step on a GPU, paper preset (`experiments/benchmarks/gpu.sh`)",
            "",
            f"`experiment=paper` with random weights ({parameters}; the VLM is InternVL2-2B's architecture), "
            f"synthetic batch of {args.batch_size} × {views} views of {size}², BEV {grid_size}×{grid_size}; one "
            f"forward + backward under bf16 autocast, no optimiser step; median of {args.repeats} after a warm-up. "
            "Peak = `torch.cuda.max_memory_allocated` over all of them.",
            "",
            "| card | batch | s / step | samples / s | peak GiB |",
            "|---|---:|---:|---:|---:|",
            f"| {torch.cuda.get_device_name()} | {args.batch_size} | {seconds:.3f} | {args.batch_size / seconds:.1f} | "
            f"{peak:.1f} |",
        ]
    )
    print(table)
    if args.write:
        write_section(args.write, "gpu", machine_description() + "\n\n" + table)
        print(f"wrote the gpu section of {args.write}")


if __name__ == "__main__":
    main()

"""The paper preset at full size: its config, the InternVL2-2B-sized VLM on the meta device (no memory, exact
shapes), and the Geometry-Aware BEV encoder + decoder at 448² / G = 128 running for real (random weights)."""

from __future__ import annotations

import pytest
import torch
from transformers import InternVLConfig, InternVLForConditionalGeneration, InternVLVisionConfig, LlamaConfig

from beacon.config import compose
from beacon.geometry import BEVGrid
from beacon.models.composed import build_model
from beacon.models.pos3d.mlp import MLPPositionEncoding3D
from beacon.models.vlm.ego_aligned import EgoAlignedVLM
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, build_tokenizer
from tests.contracts.vlm import synthetic_batch

pytestmark = pytest.mark.slow


def test_paper_config() -> None:
    cfg = compose(["experiment=paper"])
    assert cfg.data.image_size == 448 and BEVGrid(cfg.data.grid.extent_m, cfg.data.grid.cell_m).size == 128
    vlm = cfg.model.vlm
    assert vlm._target_.endswith("InternVLHF")
    assert (vlm.lora_rank, vlm.lora_alpha, vlm.lora_dropout) == (16, 256, 0.05)
    assert not vlm.train_vision_tower and not vlm.train_language_model and vlm.vision_width == 1024
    assert cfg.model.image_branch._target_.endswith("DINOv2ImageBranch") and cfg.model.image_branch.freeze
    assert list(cfg.stages) == ["stage1", "stage2"]
    # Self-contained: the paper's optimiser, accumulation and precision, and where the DINOv2 weights are read.
    assert cfg.optim.stage2.batch_size == 4 and cfg.optim.stage2.lr == 2.0e-5 and cfg.optim.stage1.max_steps == -1
    assert cfg.trainer.accumulate_grad_batches == 2 and cfg.trainer.precision == "bf16-mixed"
    assert cfg.model.image_branch.weights_path.endswith("dinov2_vits14.safetensors")


def test_internvl2_2b_sized_vlm_on_the_meta_device() -> None:
    """InternViT-300M-448px + an InternLM2-1.8B-shaped language model (as transformers' converter maps it to Llama)."""
    tokenizer = build_tokenizer()
    vision = InternVLVisionConfig(
        hidden_size=1024,
        num_hidden_layers=24,
        num_attention_heads=16,
        intermediate_size=4096,
        image_size=[448, 448],
        patch_size=[14, 14],
    )
    text = LlamaConfig(
        hidden_size=2048,
        num_hidden_layers=24,
        num_attention_heads=16,
        num_key_value_heads=8,
        intermediate_size=8192,
        vocab_size=92553,
        tie_word_embeddings=False,
    )
    config = InternVLConfig(
        vision_config=vision.to_dict(),
        text_config=text.to_dict(),
        image_token_id=tokenizer.convert_tokens_to_ids(IMAGE_TOKEN),
    )
    with torch.device("meta"):
        model = InternVLForConditionalGeneration(config)
        vlm = EgoAlignedVLM(model, tokenizer, MLPPositionEncoding3D(1024), lora_rank=16, lora_alpha=256)
    assert vlm.tokens_per_view == 256  # (448 / 14)² · 0.5²
    total = sum(p.numel() for p in vlm.parameters())
    assert 2.0e9 < total < 2.4e9, f"{total / 1e9:.2f} B parameters"
    lora = sum(p.numel() for n, p in vlm.named_parameters() if "lora_" in n)
    # r16 on q, k, v, o, gate, up, down of 24 layers: r·(in + out) each.
    per_layer = 16 * ((2048 + 2048) + (2048 + 1024) + (2048 + 1024) + (2048 + 2048) + 3 * (2048 + 8192))
    assert lora == 24 * per_layer
    frozen_vision = all(not p.requires_grad for p in vlm.model.model.vision_tower.parameters())
    assert frozen_vision and all(p.requires_grad for p in vlm.model.model.multi_modal_projector.parameters())


def test_paper_bev_encoder_and_decoder_run_at_full_size() -> None:
    # A small VLM, the paper BEV path; DINOv2 randomly initialised (its weights file is a local download).
    cfg = compose(
        ["experiment=paper", "model/vlm=tiny", "model.vlm.image_size=448", "model.image_branch.weights_path=null"]
    )
    model = build_model(cfg.model, BEVGrid(6.4, 0.1))
    batch = synthetic_batch(batch=1, size=448)
    with torch.no_grad():
        output = model(batch)
    assert output.head.logits.shape == (1, 128, 128)
    assert model.bev_encoder.out_channels > 0
    dino = model.bev_encoder.image_branch
    assert all(not p.requires_grad for p in dino.backbone.parameters()), "DINOv2 is frozen in the paper preset"

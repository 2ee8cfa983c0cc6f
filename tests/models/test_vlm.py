"""The Ego-Aligned VLM: patch positions, the prompt, loading a local -hf folder, and what trains."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from transformers import InternVLConfig, InternVLForConditionalGeneration, InternVLVisionConfig, Qwen2Config

from beacon.geometry import rig, unproject_depth
from beacon.models.pos3d.mlp import MLPPositionEncoding3D
from beacon.models.vlm.internvl_hf import InternVLHF
from beacon.models.vlm.patch_xyz import patch_positions
from beacon.models.vlm.tiny import TinyVLM
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, NAV_TOKEN, UNK, build_tokenizer
from tests.contracts.vlm import synthetic_batch


def test_patch_positions_are_medians_of_valid_pixels() -> None:
    intrinsics, cam_to_agent = rig(size=(8, 8))
    depth = torch.rand(1, 4, 8, 8) * 4 + 0.5
    depth[0, 0, :4, :4] = 0.0  # one patch (of 2×2 patches per view) without valid depth
    depth[0, 1, 4:, 4:][0, 0] = 0.0  # one invalid pixel in another patch
    xyz, valid = patch_positions(depth, intrinsics[None], cam_to_agent[None], (2, 2))
    points = unproject_depth(depth, intrinsics[None], cam_to_agent[None])[0].numpy()
    for view in range(4):
        for row in range(2):
            for col in range(2):
                block = points[view, 4 * row : 4 * row + 4, 4 * col : 4 * col + 4].reshape(-1, 3)
                ok = depth[0, view, 4 * row : 4 * row + 4, 4 * col : 4 * col + 4].reshape(-1).numpy() > 0
                k = (view, row * 2 + col)  # xyz and valid are (B·V, patches)
                if not ok.any():
                    assert not valid[k] and torch.all(xyz[k] == 0)
                    continue
                # torch's median of an even count is the lower middle value
                expected = np.sort(block[ok], axis=0)[(ok.sum() - 1) // 2]
                assert valid[k] and np.allclose(xyz[k].numpy(), expected, atol=1e-5)


def test_tokenizer_maps_unknown_words_and_keeps_special_tokens() -> None:
    tokenizer = build_tokenizer()
    ids = tokenizer("go behind the zebra", add_special_tokens=False)["input_ids"]
    assert ids[-1] == tokenizer.convert_tokens_to_ids(UNK) and ids.count(ids[-1]) == 1
    assert tokenizer.convert_tokens_to_ids(NAV_TOKEN) != tokenizer.convert_tokens_to_ids(UNK)


def test_prompt_layout_and_truncation() -> None:
    vlm = TinyVLM(MLPPositionEncoding3D(128), max_instruction_tokens=5)
    tokens = vlm.tokenize(["go behind the red sofa and then a lot more words", "go"])
    ids = tokens["input_ids"]
    assert (ids == vlm.image_token_id).sum(1).tolist() == [4 * 16, 4 * 16]
    assert tokens["instruction_mask"].sum(1).tolist() == [5 + 1, 1 + 1]  # truncated to 5 words, plus [NAV]
    nav = (ids == vlm.nav_token_id).nonzero()[:, 1]
    assert tokens["attention_mask"][1, nav[1] + 1 :].sum() == 0  # padding after the shorter prompt's [NAV]


def test_the_tiny_vlm_trains_a_stage1_step() -> None:
    torch.manual_seed(0)
    vlm = TinyVLM(MLPPositionEncoding3D(128))
    batch = synthetic_batch()
    optimiser = torch.optim.AdamW([p for p in vlm.parameters() if p.requires_grad], lr=1e-3)
    losses = []
    for _ in range(4):
        out = vlm(batch, answers=batch["stage1_answer"])
        loss = torch.nn.functional.cross_entropy(
            out.logits[:, :-1].flatten(0, 1), out.labels[:, 1:].flatten(), ignore_index=-100
        )
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0], f"Stage-1 loss did not fall on a repeated batch: {losses}"


@pytest.fixture(scope="module")
def local_internvl(tmp_path_factory):
    """A tiny InternVL saved in the -hf layout (config.json, weights, tokenizer) — a stand-in for InternVL2-2B-hf."""
    folder = tmp_path_factory.mktemp("internvl_hf")
    tokenizer = build_tokenizer()
    tokenizer.save_pretrained(folder)
    vision = InternVLVisionConfig(
        hidden_size=64,
        num_hidden_layers=1,
        num_attention_heads=2,
        intermediate_size=128,
        image_size=[112, 112],
        patch_size=[14, 14],
    )
    text = Qwen2Config(
        hidden_size=64,
        num_hidden_layers=1,
        num_attention_heads=2,
        num_key_value_heads=1,
        intermediate_size=128,
        vocab_size=len(tokenizer),
        tie_word_embeddings=False,
    )
    config = InternVLConfig(
        vision_config=vision.to_dict(),
        text_config=text.to_dict(),
        image_token_id=tokenizer.convert_tokens_to_ids(IMAGE_TOKEN),
    )
    InternVLForConditionalGeneration(config).save_pretrained(folder)
    return folder


def test_internvl_hf_loads_a_local_folder_with_the_papers_freezing(local_internvl) -> None:
    vlm = InternVLHF(MLPPositionEncoding3D(64), str(local_internvl), vision_width=64, dtype="float32")
    trainable = {n for n, p in vlm.named_parameters() if p.requires_grad}
    assert any("lora_A" in n for n in trainable) and any("multi_modal_projector" in n for n in trainable)
    assert any(n.startswith("pos3d.") for n in trainable)
    assert not any("vision_tower" in n for n in trainable), "the vision tower is frozen"
    base_language = [n for n in trainable if "language_model" in n and "lora_" not in n and "embed_tokens" not in n]
    assert not base_language, f"language-model weights must stay frozen: {base_language[:3]}"
    assert not any("vision_tower" in n and "lora_" in n for n in trainable), "LoRA is scoped to the language model"
    batch = synthetic_batch()
    out = vlm(batch, answers=batch["stage1_answer"])
    torch.nn.functional.cross_entropy(
        out.logits[:, :-1].flatten(0, 1), out.labels[:, 1:].flatten(), ignore_index=-100
    ).backward()
    grad = vlm.model.get_input_embeddings().weight.grad
    rows = grad.abs().sum(1).nonzero().flatten().tolist()
    assert rows == [vlm.nav_token_id], "only the new [NAV] embedding row trains"


def test_internvl_hf_refuses_what_it_cannot_load(local_internvl, tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="not a local model folder"):
        InternVLHF(MLPPositionEncoding3D(64), str(tmp_path / "nothing"), vision_width=64)
    with pytest.raises(ValueError, match="vision width"):
        InternVLHF(MLPPositionEncoding3D(64), str(local_internvl), vision_width=1024, dtype="float32")

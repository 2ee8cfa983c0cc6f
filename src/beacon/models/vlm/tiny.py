"""``vlm=tiny``: the InternVL architecture from a small config, randomly initialised, with the procedural tokenizer.

Everything trains here (vision tower and language model too): there are no pretrained weights to preserve, and a
random language model adapted by LoRA alone would not learn. LoRA is still injected, so the adapter path is
exercised on a laptop exactly as at paper scale.
"""

from __future__ import annotations

from torch import nn
from transformers import InternVLConfig, InternVLForConditionalGeneration, InternVLVisionConfig, Qwen2Config

from beacon.models.vlm.ego_aligned import EgoAlignedVLM
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, build_tokenizer
from beacon.registry import register


def language_config(width: int, layers: int, heads: int, vocabulary: int) -> Qwen2Config:
    """The tiny preset's Qwen2 language model: ``width`` wide, ``layers`` deep, grouped-query attention with half
    as many key/value heads, an MLP twice as wide, untied output embeddings."""
    return Qwen2Config(
        hidden_size=width,
        num_hidden_layers=layers,
        num_attention_heads=heads,
        num_key_value_heads=max(1, heads // 2),
        intermediate_size=2 * width,
        vocab_size=vocabulary,
        max_position_embeddings=1024,
        tie_word_embeddings=False,
    )


@register("vlm", "tiny")
class TinyVLM(EgoAlignedVLM):
    """A few-layer InternVL (InternViT-style vision tower + Qwen2 language model) built from scratch; the
    tokenizer's vocabulary is the procedural one plus ``extra_words``; ``train_base`` trains every weight."""

    def __init__(
        self,
        pos3d: nn.Module,
        image_size: int = 112,
        patch_size: int = 14,
        vision_width: int = 128,
        vision_layers: int = 2,
        text_width: int = 256,
        text_layers: int = 2,
        heads: int = 4,
        downsample_ratio: float = 0.5,
        lora_rank: int = 16,
        lora_alpha: int = 32,
        lora_dropout: float = 0.05,
        max_instruction_tokens: int = 48,
        extra_words: tuple[str, ...] = (),
        train_base: bool = True,
    ) -> None:
        tokenizer = build_tokenizer(extra_words=extra_words)
        vision = InternVLVisionConfig(
            hidden_size=vision_width,
            num_hidden_layers=vision_layers,
            num_attention_heads=heads,
            intermediate_size=4 * vision_width,
            image_size=[image_size, image_size],
            patch_size=[patch_size, patch_size],
        )
        text = language_config(text_width, text_layers, heads, len(tokenizer))
        config = InternVLConfig(
            vision_config=vision.to_dict(),
            text_config=text.to_dict(),
            image_token_id=tokenizer.convert_tokens_to_ids(IMAGE_TOKEN),
            downsample_ratio=downsample_ratio,
        )
        super().__init__(
            InternVLForConditionalGeneration(config),
            tokenizer,
            pos3d,
            lora_rank,
            lora_alpha,
            lora_dropout,
            train_vision_tower=train_base,
            train_language_model=train_base,
            max_instruction_tokens=max_instruction_tokens,
        )

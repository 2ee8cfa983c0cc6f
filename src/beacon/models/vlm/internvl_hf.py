"""``vlm=internvl_hf``: a pretrained InternVL in transformers' -hf format, loaded from a local folder.

Works with InternVL3-1B/2B-hf or InternVL2_5-2B-MPO-hf, and with InternVL2-2B once converted by transformers'
``convert_internvl_weights_to_hf.py`` (docs/architecture.md says how). Never a hub download (``local_files_only``),
never ``trust_remote_code``. ``pretrained_path`` may also name a folder of the shipped foundation (``tiny-vlm``,
src/beacon/zoo/), whose files are checked against its card before loading. The paper's setting: LoRA r16 / α256 /
p0.05 on the language model, the projector, E3D and the [NAV] embedding trained; the vision tower and the language
model's own weights frozen.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from beacon import zoo
from beacon.models.vlm.ego_aligned import EgoAlignedVLM
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, NAV_TOKEN
from beacon.registry import register

DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16, "float16": torch.float16}


@register("vlm", "internvl_hf")
class InternVLHF(EgoAlignedVLM):
    """InternVLForConditionalGeneration + its tokenizer from ``pretrained_path``, with [NAV] added."""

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
        from transformers import AutoTokenizer, InternVLForConditionalGeneration

        folder = (
            zoo.verified_folder(pretrained_path)
            if zoo.is_entry(pretrained_path)
            else Path(pretrained_path).expanduser()
        )
        if not (folder / "config.json").is_file():
            raise FileNotFoundError(
                f"vlm.pretrained_path={pretrained_path!r} is not a local model folder with a "
                "config.json (weights are only loaded from local paths; see docs/architecture.md)"
            )
        tokenizer = AutoTokenizer.from_pretrained(folder, local_files_only=True, trust_remote_code=False)
        if tokenizer.convert_tokens_to_ids(IMAGE_TOKEN) in (None, tokenizer.unk_token_id):
            raise ValueError(f"{folder}'s tokenizer has no {IMAGE_TOKEN} token: not an InternVL -hf checkpoint")
        tokenizer.add_special_tokens({"additional_special_tokens": [NAV_TOKEN]})
        model = InternVLForConditionalGeneration.from_pretrained(
            folder, local_files_only=True, trust_remote_code=False, dtype=DTYPES[dtype]
        )
        if model.config.vision_config.hidden_size != vision_width:
            raise ValueError(
                f"vlm.vision_width={vision_width} but {folder} has a vision width of "
                f"{model.config.vision_config.hidden_size}; set vlm.vision_width to match"
            )
        model.resize_token_embeddings(len(tokenizer))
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

"""The Ego-Aligned VLM core, shared by the tiny (random init) and the pretrained (local folder) variants.

Prompt, per sample (image tokens replace ``<IMG_CONTEXT>`` placeholders, as in InternVL):

    <s> front <IMG>×n left <IMG>×n back <IMG>×n right <IMG>×n instruction : {words} [NAV] ({answer} </s>)

The answer part is present in Stage 1 only, where the language-modelling loss is taken on it alone. F_NAV is the
final hidden state at the [NAV] position, found by its token id, so padding cannot shift it. The prompts of one
observation share everything before the instruction's words, which the language model runs once for them
(``_shared_prefix_hidden``).

Vision path (transformers' native modules by name): ``vision_tower`` → drop CLS → **+ E3D(patch xyz)** on the
patch grid → ``pixel_shuffle`` → ``multi_modal_projector``. The 3D position encoding is added after the vision
tower and before pixel shuffle, at the vision width, so every patch keeps its own position (LLaVA-3D and
SpatialVLA add theirs before the projector too).
"""

from __future__ import annotations

import warnings

import torch
from torch import nn
from transformers import DynamicCache

from beacon.geometry import VIEW_NAMES
from beacon.models.kinds import VLMOutput
from beacon.models.observations import distinct_observations, views_of
from beacon.models.vlm.patch_xyz import patch_positions
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, NAV_TOKEN

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
LORA_TARGETS = r".*language_model.*\.(q_proj|k_proj|v_proj|o_proj|gate_proj|up_proj|down_proj)"
IGNORE_INDEX = -100


class EgoAlignedVLM(nn.Module):
    """InternVL + [NAV] + E3D + LoRA on the language model.

    Trainable: the projector, E3D, the embeddings of the new tokens, and LoRA (rank 0 disables it); the vision
    tower and the language model's own weights only when ``train_vision_tower`` / ``train_language_model``.
    """

    def __init__(
        self,
        model: nn.Module,
        tokenizer,
        pos3d: nn.Module,
        lora_rank: int = 16,
        lora_alpha: int = 256,
        lora_dropout: float = 0.05,
        train_vision_tower: bool = False,
        train_language_model: bool = False,
        max_instruction_tokens: int = 48,
        new_tokens: tuple[str, ...] = (NAV_TOKEN,),
    ) -> None:
        super().__init__()
        self.model = model
        self.tokenizer = tokenizer
        self.pos3d = pos3d
        self.max_instruction_tokens = max_instruction_tokens
        self.image_token_id = tokenizer.convert_tokens_to_ids(IMAGE_TOKEN)
        self.nav_token_id = tokenizer.convert_tokens_to_ids(NAV_TOKEN)
        if self.image_token_id != model.config.image_token_id:
            raise ValueError(
                f"tokenizer's {IMAGE_TOKEN} id {self.image_token_id} differs from the model's "
                f"image_token_id {model.config.image_token_id}"
            )
        vision = model.config.vision_config
        self.patch_grid = (vision.image_size[0] // vision.patch_size[0], vision.image_size[1] // vision.patch_size[1])
        ratio = model.config.downsample_ratio
        self.tokens_per_view = int(self.patch_grid[0] * ratio) * int(self.patch_grid[1] * ratio)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.lora_rank = lora_rank
        if lora_rank > 0:
            from peft import LoraConfig, inject_adapter_in_model

            config = LoraConfig(
                r=lora_rank, lora_alpha=lora_alpha, lora_dropout=lora_dropout, target_modules=LORA_TARGETS
            )
            inject_adapter_in_model(config, model)
        self._set_trainable(train_vision_tower, train_language_model, new_tokens)
        self.views_prefix = self._views_prefix()
        self._prefix = self.views_prefix + self._words("instruction :")

    # ---- trainable parameters ------------------------------------------------------------------------------
    def _set_trainable(self, vision: bool, language: bool, new_tokens: tuple[str, ...]) -> None:
        inner = self.model.model
        for name, parameter in self.model.named_parameters():
            parameter.requires_grad = "lora_" in name
        for parameter in inner.multi_modal_projector.parameters():
            parameter.requires_grad = True
        for parameter in inner.vision_tower.parameters():
            parameter.requires_grad = vision
        for name, parameter in inner.language_model.named_parameters():
            if "lora_" not in name:
                parameter.requires_grad = language
        if language:
            self.model.lm_head.weight.requires_grad = True
        embeddings = self.model.get_input_embeddings().weight
        self.trained_rows = None  # token ids whose embedding rows alone train, when the embedding is otherwise frozen
        if not embeddings.requires_grad:  # train only the rows of the new tokens
            rows = torch.tensor(self.tokenizer.convert_tokens_to_ids(list(new_tokens)))
            self.trained_rows = rows
            keep = torch.zeros(embeddings.shape[0], 1, dtype=embeddings.dtype)
            keep[rows] = 1.0
            embeddings.requires_grad = True
            embeddings.register_hook(lambda grad: grad * keep.to(grad.device, grad.dtype))

    def trained_parts(self) -> dict[str, int]:
        """Parameters that train, by part: ``lora``, ``projector``, ``vision_tower``, ``language_model`` (its own
        weights and the output head), ``new_token_rows`` (the embedding rows of the added tokens, when the rest of
        the embedding is frozen)."""
        embeddings = self.model.get_input_embeddings().weight
        parts = dict.fromkeys(("lora", "projector", "vision_tower", "language_model", "new_token_rows"), 0)
        for name, parameter in self.model.named_parameters():
            if not parameter.requires_grad:
                continue
            if "lora_" in name:
                parts["lora"] += parameter.numel()
            elif parameter is embeddings and self.trained_rows is not None:
                parts["new_token_rows"] += len(self.trained_rows) * embeddings.shape[1]
            elif name.startswith("model.multi_modal_projector"):
                parts["projector"] += parameter.numel()
            elif name.startswith("model.vision_tower"):
                parts["vision_tower"] += parameter.numel()
            else:
                parts["language_model"] += parameter.numel()
        return parts

    @property
    def hidden_size(self) -> int:
        return self.model.config.text_config.hidden_size

    # ---- prompt --------------------------------------------------------------------------------------------
    def _words(self, text: str) -> list[int]:
        return self.tokenizer(text, add_special_tokens=False)["input_ids"]

    def _instruction_ids(self, instruction: str) -> list[int]:
        """Token ids of an instruction: unknown words become the tokenizer's unknown token and a longer instruction
        is cut to ``max_instruction_tokens`` — each with a warning that says how much; empty ones are refused."""
        if not instruction.strip():
            raise ValueError("an instruction is empty")
        ids = self._words(instruction)
        unknown = self.tokenizer.unk_token_id
        if unknown is not None and unknown in ids:
            warnings.warn(
                f"{ids.count(unknown)} of {len(ids)} tokens of {instruction!r} are unknown to the tokenizer "
                f"(mapped to {self.tokenizer.unk_token})",
                stacklevel=3,
            )
        if len(ids) > self.max_instruction_tokens:
            warnings.warn(
                f"instruction of {len(ids)} tokens truncated to max_instruction_tokens={self.max_instruction_tokens}: "
                f"{instruction[:60]!r}…",
                stacklevel=3,
            )
        return ids[: self.max_instruction_tokens]

    def _views_prefix(self) -> list[int]:
        """The ids every prompt starts with: ``<s>`` and each view's name and image-token placeholders."""
        ids = [self.tokenizer.bos_token_id] if self.tokenizer.bos_token_id is not None else []
        for name in VIEW_NAMES:
            ids += self._words(name) + [self.image_token_id] * self.tokens_per_view
        return ids

    def tokenize(self, instructions: list[str], answers: list[str] | None = None) -> dict[str, torch.Tensor]:
        """Prompt ids (B, T) right-padded, attention_mask, instruction_mask (instruction words and [NAV]) and, with
        answers, labels (B, T) that are −100 everywhere but on the answer tokens and the end-of-sequence token."""
        rows, masks, labels = [], [], []
        for k, instruction in enumerate(instructions):
            words = self._instruction_ids(instruction)
            ids = self._prefix + words + [self.nav_token_id]
            mask = [0] * len(self._prefix) + [1] * (len(words) + 1)
            label = [IGNORE_INDEX] * len(ids)
            if answers is not None:
                answer = [*self._words(answers[k]), self.tokenizer.eos_token_id]
                ids, mask, label = ids + answer, mask + [0] * len(answer), label + answer
            rows.append(ids)
            masks.append(mask)
            labels.append(label)
        length = max(len(r) for r in rows)
        pad = self.tokenizer.pad_token_id
        out = {
            "input_ids": torch.tensor([r + [pad] * (length - len(r)) for r in rows]),
            "attention_mask": torch.tensor([[1] * len(r) + [0] * (length - len(r)) for r in rows]),
            "instruction_mask": torch.tensor([m + [0] * (length - len(m)) for m in masks], dtype=torch.bool),
        }
        if answers is not None:
            out["labels"] = torch.tensor([lb + [IGNORE_INDEX] * (length - len(lb)) for lb in labels])
        return out

    # ---- forward -------------------------------------------------------------------------------------------
    def vision_patches(self, rgb: torch.Tensor) -> torch.Tensor:
        """rgb uint8 (B, V, 3, H, W) -> the vision tower's patch features (B·V, P, C), CLS dropped."""
        inner = self.model.model
        pixels = rgb.flatten(0, 1).float() / 255.0
        size = self.model.config.vision_config.image_size
        if tuple(pixels.shape[-2:]) != tuple(size):
            pixels = nn.functional.interpolate(pixels, size=tuple(size), mode="bilinear", align_corners=False)
        pixels = ((pixels - self.mean) / self.std).to(inner.vision_tower.dtype)
        return inner.vision_tower(pixel_values=pixels).last_hidden_state[:, 1:]

    def image_features(
        self,
        rgb: torch.Tensor,
        depth: torch.Tensor,
        intrinsics: torch.Tensor,
        cam_to_agent: torch.Tensor,
        patches: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """rgb uint8 (B, V, 3, H, W) and depth (B, V, H, W) -> image tokens (B, V·n, D); ``patches``: the vision
        tower's features of ``rgb`` when the caller has them already."""
        inner = self.model.model
        batch, views = rgb.shape[:2]
        patches = self.vision_patches(rgb) if patches is None else patches
        xyz, valid = patch_positions(depth, intrinsics, cam_to_agent, self.patch_grid)
        patches = self.pos3d(patches, xyz.to(patches.dtype), valid)
        grid = patches.reshape(batch * views, *self.patch_grid, -1)
        shuffled = inner.pixel_shuffle(grid, scale_factor=self.model.config.downsample_ratio)
        tokens = inner.multi_modal_projector(shuffled.reshape(batch * views, -1, shuffled.shape[-1]))
        return tokens.reshape(batch, views * tokens.shape[1], -1)

    def embed(self, batch: dict, input_ids: torch.Tensor, patches: torch.Tensor | None = None) -> torch.Tensor:
        """Input embeddings (B, T, D) of prompt ids (B, T) whose image placeholders hold the batch's image tokens
        (``patches``: :meth:`vision_patches` of the batch, when the caller has them). Without ``patches``, samples
        that share an observation (``batch["observation"]``) have their image tokens computed once."""
        embeddings = self.model.get_input_embeddings()(input_ids)
        shared = distinct_observations(batch) if patches is None else None
        views = views_of(batch, None if shared is None else shared[0])
        images = self.image_features(views["rgb"], views["depth"], views["intrinsics"], views["cam_to_agent"], patches)
        if shared is not None:
            images = images[shared[1]]
        image_slots = (input_ids == self.image_token_id)[..., None]
        return embeddings.masked_scatter(image_slots, images.to(embeddings.dtype))

    def _whole_prompts_hidden(self, embeddings: torch.Tensor, attention_mask: torch.Tensor) -> torch.Tensor:
        """The language model's final hidden states (B, T, D), every prompt run whole."""
        return self.model.model.language_model(
            inputs_embeds=embeddings, attention_mask=attention_mask
        ).last_hidden_state

    def _shared_prefix_hidden(
        self, embeddings: torch.Tensor, attention_mask: torch.Tensor, first: torch.Tensor, inverse: torch.Tensor
    ) -> torch.Tensor:
        """The language model's final hidden states (B, T, D) of prompts whose common prefix (the views and
        "instruction :", the same ids in every prompt) is run once per distinct observation.

        The attention is causal and the prefix comes first, so its states do not depend on the instruction: the
        prefix runs on the U observations (``first`` (U,)), its keys and values are handed to each of their
        instructions (``inverse`` (B,)), and the rest of every prompt attends to them from its own positions.
        The states equal those of the whole prompts run one by one (tests/models/test_observations.py), and
        gradients through the shared prefix add up over its instructions; in training, dropout inside the prefix
        draws one mask per observation.
        """
        language_model = self.model.model.language_model
        prefix = len(self._prefix)
        cache = DynamicCache(config=language_model.config)
        head = language_model(inputs_embeds=embeddings[first, :prefix], cache=cache, use_cache=True).last_hidden_state
        if cache.get_seq_length() != prefix:
            raise RuntimeError(f"the language model cached {cache.get_seq_length()} of the prefix's {prefix} positions")
        cache.batch_select_indices(inverse)
        positions = torch.arange(prefix, embeddings.shape[1], device=embeddings.device)[None]
        tail = language_model(
            inputs_embeds=embeddings[:, prefix:],
            attention_mask=attention_mask,
            cache=cache,
            position_ids=positions,
            use_cache=True,
        ).last_hidden_state
        return torch.cat([head[inverse], tail], dim=1)

    def forward(self, batch: dict, with_logits: bool = False, answers: list[str] | None = None) -> VLMOutput:
        """VLM output for a batch (the layout of docs/geometry.md, with ``instruction`` strings); with ``answers`` the
        prompt ends in the answer and the output carries ``labels`` for the language-modelling loss."""
        device = batch["depth"].device
        tokens = {k: v.to(device) for k, v in self.tokenize(batch["instruction"], answers).items()}
        embeddings = self.embed(batch, tokens["input_ids"])
        shared = distinct_observations(batch)
        # Gradient checkpointing drops a cache in training, so the prefix's keys and values could not be handed on.
        if shared is None or self.model.model.language_model.is_gradient_checkpointing:
            hidden = self._whole_prompts_hidden(embeddings, tokens["attention_mask"])
        else:
            hidden = self._shared_prefix_hidden(embeddings, tokens["attention_mask"], *shared)
        nav_rows, nav_cols = (tokens["input_ids"] == self.nav_token_id).nonzero(as_tuple=True)
        if nav_rows.numel() != hidden.shape[0] or not torch.equal(
            nav_rows, torch.arange(hidden.shape[0], device=device)
        ):
            raise RuntimeError("every prompt must hold exactly one [NAV] token")
        nav = hidden[nav_rows, nav_cols]
        logits = self.model.lm_head(hidden) if with_logits or answers is not None else None
        return VLMOutput(
            nav=nav, hidden=hidden, hidden_mask=tokens["instruction_mask"], logits=logits, labels=tokens.get("labels")
        )

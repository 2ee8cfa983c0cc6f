"""Pretraining the tiny VLM on grounded questions (:mod:`beacon.foundation.grounded_qa`), and measuring it.

The model is the InternVL architecture of ``vlm=tiny`` (transformers' InternVLForConditionalGeneration and the
procedural word-level tokenizer, extended by the questions' words), every weight trained, no 3D position encoding
and no LoRA: the plain VLM that Stage 1 later adapts, as the paper adapts InternVL2. A training sequence is one
observation and several questions about it, a conversation:

    <s> front <IMG>×n left <IMG>×n back <IMG>×n right <IMG>×n question : {q1} answer : {a1} </s> question : …

with the language-modelling loss on the answers and their ``</s>``, and optionally a grounding loss on one attention
head (:meth:`VLMPretraining.grounding_loss`): where a question names one piece, the head learns to look at that
piece's image tokens — what a real VLM's grounding data teaches it. It is measured one question at a time
(single-turn prompts ending in ``answer :``): exact match by kind, teacher-forced (every answer token the most
likely one, which is what greedy decoding would write), and for pointing the decoded point inside the piece's mask.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from rich.progress import track
from torch import nn
from torch.utils.data import Dataset

from beacon.foundation.curve import Curve
from beacon.foundation.grounded_qa import ANSWER, KINDS, QA, QUESTION, WORDS, in_mask
from beacon.foundation.grounded_views import CATEGORY_NAMES, COLOUR_NAMES, GroundedViews
from beacon.lit.schedule import warmup_cosine
from beacon.models.pos3d.none import NoPositionEncoding3D
from beacon.models.vlm.ego_aligned import IGNORE_INDEX, EgoAlignedVLM
from beacon.models.vlm.tiny import TinyVLM

#: The kinds of question whose answer is about the one piece ``QA.slot`` the question names.
GROUNDED_KINDS = ("point", "view", "where", "colour", "category")
#: The attention head the grounding loss supervises: the first head of the language model's last layer.
GROUNDING_HEAD = 0


class Conversations(Dataset):
    """Conversations (lists of :class:`QA` about one observation; empty ones are left out), each with its
    observation of ``views``: rgb uint8 (V, 3, H, W), depth float32 (V, H, W), intrinsics (V, 3, 3), cam_to_agent
    (V, 4, 4), instance (V, H, W), the furniture table's table_instance, table_category, table_colour (S,)
    (−1 empty), and ``qa``."""

    def __init__(self, views: GroundedViews, conversations: list[list[QA]]) -> None:
        self.views, self.conversations = views, [turns for turns in conversations if turns]

    def __len__(self) -> int:
        return len(self.conversations)

    def __getitem__(self, index: int) -> dict[str, Any]:
        turns = self.conversations[index]
        observation = turns[0].index
        return {
            "rgb": torch.from_numpy(self.views.rgb[observation]).permute(0, 3, 1, 2),
            "depth": torch.from_numpy(self.views.depth[observation].astype(np.float32)),
            "intrinsics": torch.from_numpy(self.views.intrinsics[observation]),
            "cam_to_agent": torch.from_numpy(self.views.cam_to_agent[observation]),
            "instance": torch.from_numpy(self.views.instance[observation].astype(np.int64)),
            "table_instance": torch.from_numpy(self.views.object_instance[observation].astype(np.int64)),
            "table_category": torch.from_numpy(self.views.category[observation].astype(np.int64)),
            "table_colour": torch.from_numpy(self.views.colour[observation].astype(np.int64)),
            "qa": turns,
        }


def collate(items: list[dict[str, Any]]) -> dict[str, Any]:
    out = {key: torch.stack([item[key] for item in items]) for key in items[0] if key != "qa"}
    out["qa"] = [item["qa"] for item in items]
    return out


def question_ids(vlm: EgoAlignedVLM, question: str) -> list[int]:
    """The ids of one question's turn up to its answer: ``question :``, the question, ``answer :``."""
    return vlm._words(QUESTION) + vlm._words(question) + vlm._words(ANSWER)


def prompt_ids(vlm: EgoAlignedVLM, question: str) -> list[int]:
    """The ids of a single-turn prompt: the views, then :func:`question_ids`."""
    return vlm.views_prefix + question_ids(vlm, question)


def next_token_logits(
    vlm: EgoAlignedVLM, batch: dict[str, Any], input_ids: torch.Tensor, attention_mask: torch.Tensor
) -> torch.Tensor:
    """(B, T, vocabulary) next-token logits of prompt ids (B, T) over the batch's views."""
    embeddings = vlm.embed(batch, input_ids)
    hidden = vlm.model.model.language_model(inputs_embeds=embeddings, attention_mask=attention_mask).last_hidden_state
    return vlm.model.lm_head(hidden)


@torch.no_grad()
def generate(vlm: EgoAlignedVLM, batch: dict[str, Any], questions: list[str], max_new_tokens: int = 16) -> list[str]:
    """Greedy answers to one question per observation of ``batch`` (the layout of docs/geometry.md), decoded up to
    ``</s>``; the prompts are right-padded, so each row's earlier positions never see another row's padding."""
    prompts = [prompt_ids(vlm, q) for q in questions]
    device = batch["depth"].device
    lengths = torch.tensor([len(p) for p in prompts])
    width, pad, eos = int(lengths.max()) + max_new_tokens, vlm.tokenizer.pad_token_id, vlm.tokenizer.eos_token_id
    ids = torch.tensor([p + [pad] * (width - len(p)) for p in prompts], device=device)
    mask = (torch.arange(width)[None] < lengths[:, None]).long().to(device)
    embeddings = vlm.embed(batch, ids)
    table = vlm.model.get_input_embeddings()
    rows, done = torch.arange(len(prompts)), torch.zeros(len(prompts), dtype=torch.bool)
    answers: list[list[int]] = [[] for _ in prompts]
    for _ in range(max_new_tokens):
        hidden = vlm.model.model.language_model(inputs_embeds=embeddings, attention_mask=mask).last_hidden_state
        token = vlm.model.lm_head(hidden[rows, lengths - 1]).argmax(-1).cpu()
        for k in rows[~done].tolist():
            if int(token[k]) == eos or int(lengths[k]) == width:
                done[k] = True
                continue
            answers[k].append(int(token[k]))
            embeddings[k, lengths[k]] = table(token[k : k + 1].to(device))[0]
            mask[k, lengths[k]] = 1
            lengths[k] += 1
        if done.all():
            break
    return [vlm.tokenizer.decode(a) for a in answers]


def patch_labels(instance: torch.Tensor, table_instance: torch.Tensor, table_label: torch.Tensor, patch: int):
    """Per patch of the vision tower, the label of the furniture piece its centre pixel shows, + 1, or 0 when that
    pixel shows no piece of the table: instance (B, V, H, W), table_instance and table_label (B, S) -> (B, V, h, w)."""
    centre = instance[..., patch // 2 :: patch, patch // 2 :: patch]
    match = (centre[..., None] == table_instance[:, None, None, None, :]) & (table_instance >= 0)[:, None, None, None]
    slot = match.long().argmax(-1)
    label = torch.gather(table_label[:, None, None, None, :].expand(*slot.shape, -1), -1, slot[..., None])[..., 0]
    return torch.where(match.any(-1), label + 1, torch.zeros_like(label))


class VLMPretraining(L.LightningModule):
    """The tiny VLM (``vlm``: TinyVLM's shape arguments) and its language-modelling loss on grounded answers, plus
    ``dense_weight`` × the cross-entropy of two linear heads on the vision tower's patches that read the category
    and the colour of the furniture piece each patch shows (what the vision tower of a real VLM brings from its own
    pretraining; the heads are not exported). ``dense_none_weight`` weighs the patches that show no furniture (most
    of them) against the furniture patches' weight of 1; ``grounding_weight`` × :meth:`grounding_loss`."""

    def __init__(
        self,
        vlm: dict[str, Any],
        optim: dict[str, Any],
        dense_weight: float = 0.0,
        dense_none_weight: float = 1.0,
        grounding_weight: float = 0.0,
    ) -> None:
        super().__init__()
        if dense_none_weight <= 0:
            raise ValueError(f"dense_none_weight must be > 0 (the heads must learn 'none'), got {dense_none_weight}")
        if grounding_weight < 0:
            raise ValueError(f"grounding_weight must be >= 0, got {grounding_weight}")
        self.save_hyperparameters()
        self.vlm = TinyVLM(NoPositionEncoding3D(), **vlm, lora_rank=0, extra_words=WORDS, train_base=True)
        self.optim = optim
        self.dense_weight = dense_weight
        self.dense_none_weight = dense_none_weight
        self.grounding_weight = grounding_weight
        if grounding_weight > 0:  # the supervised head's attention weights are only returned by eager attention
            self.vlm.model.set_attn_implementation("eager")
        width = int(vlm["vision_width"])
        self.dense_heads = nn.ModuleDict(
            {"category": nn.Linear(width, len(CATEGORY_NAMES) + 1), "colour": nn.Linear(width, len(COLOUR_NAMES) + 1)}
        )

    # ---- sequences -----------------------------------------------------------------------------------------
    def prompt(self, question: str) -> list[int]:
        return prompt_ids(self.vlm, question)

    def sequences(self, conversations: list[list[QA]]) -> dict[str, torch.Tensor]:
        """input_ids, attention_mask and labels (B, T), right-padded: each row the views and its questions in turn,
        labelled on the answers and their end-of-sequence tokens; grounding_slot (B, T): at each position that
        predicts a token of a :data:`GROUNDED_KINDS` answer, the furniture slot the question names, else −1."""
        eos, rows, labels, slots = self.vlm.tokenizer.eos_token_id, [], [], []
        for turns in conversations:
            ids, label = list(self.vlm.views_prefix), [IGNORE_INDEX] * len(self.vlm.views_prefix)
            slot = [-1] * len(ids)
            for qa in turns:
                question = question_ids(self.vlm, qa.question)
                answer = [*self.vlm._words(qa.answer), eos]
                named = qa.slot if qa.kind in GROUNDED_KINDS else -1
                ids += question + answer
                label += [IGNORE_INDEX] * len(question) + answer
                slot += [-1] * (len(question) - 1) + [named] * len(answer) + [-1]
            rows.append(ids)
            labels.append(label)
            slots.append(slot)
        length, pad = max(len(r) for r in rows), self.vlm.tokenizer.pad_token_id
        return {
            "input_ids": torch.tensor([r + [pad] * (length - len(r)) for r in rows]),
            "attention_mask": torch.tensor([[1] * len(r) + [0] * (length - len(r)) for r in rows]),
            "labels": torch.tensor([lb + [IGNORE_INDEX] * (length - len(lb)) for lb in labels]),
            "grounding_slot": torch.tensor([s + [-1] * (length - len(s)) for s in slots]),
        }

    def logits(self, batch: dict[str, Any], input_ids: torch.Tensor, attention_mask: torch.Tensor) -> torch.Tensor:
        return next_token_logits(self.vlm, batch, input_ids, attention_mask)

    def dense_targets(self, batch: dict[str, Any]) -> dict[str, torch.Tensor]:
        """Per dense head, the label + 1 of the furniture each patch shows, 0 for none: (B·V, P)."""
        vision = self.vlm.model.config.vision_config
        if batch["instance"].shape[-1] != vision.image_size[0]:
            raise ValueError("the dense heads need views of the vision tower's image size (the patches' labels)")
        return {
            task: patch_labels(batch["instance"], batch["table_instance"], batch[f"table_{task}"], vision.patch_size[0])
            .flatten(0, 1)
            .flatten(1)
            for task in self.dense_heads
        }

    def dense_loss(self, batch: dict[str, Any], patches: torch.Tensor) -> torch.Tensor:
        """The heads' weighted cross-entropy on the patches (B·V, P, C) of the batch's views."""
        loss = patches.new_zeros(())
        for task, target in self.dense_targets(batch).items():
            head = self.dense_heads[task]
            weight = patches.new_ones(head.out_features)
            weight[0] = self.dense_none_weight
            loss = loss + F.cross_entropy(head(patches).flatten(0, 1), target.flatten(), weight=weight)
        return loss

    def piece_tokens(self, batch: dict[str, Any]) -> torch.Tensor:
        """Per furniture slot of the table, the share of the piece's mask pixels that each image token's cell holds
        (each view's tokens in the order the prompt lays them out): (B, S, V·n), zero for empty slots."""
        vision, inner = self.vlm.model.config.vision_config, self.vlm.model.model
        instance, table = batch["instance"], batch["table_instance"]
        if instance.shape[-1] != vision.image_size[0]:
            raise ValueError("the grounding targets need views of the vision tower's image size (the tokens' cells)")
        masks = (instance[:, None] == table[:, :, None, None, None]) & (table >= 0)[..., None, None, None]
        batch_size, slots = masks.shape[:2]
        per_patch = F.avg_pool2d(masks.flatten(0, 2)[:, None].float(), vision.patch_size[0])[:, 0, :, :, None]
        per_token = inner.pixel_shuffle(per_patch, scale_factor=self.vlm.model.config.downsample_ratio).sum(-1)
        mass = per_token.reshape(batch_size, slots, -1)
        return mass / mass.sum(-1, keepdim=True).clamp_min(1e-12)

    def grounding_loss(
        self, batch: dict[str, Any], tokens: dict[str, torch.Tensor], attention: torch.Tensor
    ) -> torch.Tensor:
        """The cross-entropy of :data:`GROUNDING_HEAD`'s attention (B, heads, T, T) of the last layer over the image
        tokens, at every position that predicts a grounded answer's token (``tokens["grounding_slot"]``), against
        :meth:`piece_tokens` of the piece the question names: the head learns to put its weight on that piece."""
        rows, positions = torch.nonzero(tokens["grounding_slot"] >= 0, as_tuple=True)
        if len(rows) == 0:
            return attention.new_zeros(())
        attended, target = self._head_on_pieces(batch, tokens, attention, rows, positions)
        return -(target * attended.clamp_min(1e-8).log()).sum(-1).mean()

    def _head_on_pieces(
        self,
        batch: dict[str, Any],
        tokens: dict[str, torch.Tensor],
        attention: torch.Tensor,
        rows: torch.Tensor,
        positions: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """At the (row, position) pairs (Q,): :data:`GROUNDING_HEAD`'s weights over the image tokens in
        ``attention`` (B, heads, T, T) and :meth:`piece_tokens` of the piece named there, each (Q, V·n)."""
        image = torch.nonzero(tokens["input_ids"][0] == self.vlm.image_token_id)[:, 0]
        attended = attention[rows, GROUNDING_HEAD, positions][:, image]
        return attended, self.piece_tokens(batch)[rows, tokens["grounding_slot"][rows, positions]]

    def losses(self, batch: dict[str, Any]) -> dict[str, torch.Tensor]:
        """``lm``: the language-modelling loss on the answers; ``dense``: the patch heads'; ``grounding``:
        :meth:`grounding_loss` (each 0 when unweighted)."""
        tokens = {k: v.to(self.device) for k, v in self.sequences(batch["qa"]).items()}
        patches = self.vlm.vision_patches(batch["rgb"])
        embeddings = self.vlm.embed(batch, tokens["input_ids"], patches)
        grounded = self.grounding_weight > 0
        out = self.vlm.model.model.language_model(
            inputs_embeds=embeddings, attention_mask=tokens["attention_mask"], output_attentions=grounded
        )
        logits = self.vlm.model.lm_head(out.last_hidden_state)
        lm = F.cross_entropy(logits[:, :-1].flatten(0, 1), tokens["labels"][:, 1:].flatten(), ignore_index=IGNORE_INDEX)
        dense = self.dense_loss(batch, patches) if self.dense_weight > 0 else lm.new_zeros(())
        grounding = self.grounding_loss(batch, tokens, out.attentions[-1]) if grounded else lm.new_zeros(())
        return {"lm": lm, "dense": dense, "grounding": grounding}

    def training_step(self, batch: dict[str, Any], batch_index: int) -> torch.Tensor:
        parts = self.losses(batch)
        loss = parts["lm"] + self.dense_weight * parts["dense"] + self.grounding_weight * parts["grounding"]
        if not torch.isfinite(loss):
            raise FloatingPointError(f"pretraining loss is {float(loss)} at step {self.global_step}")
        self.log("pretrain/loss", loss, prog_bar=True, batch_size=len(batch["qa"]))
        for name, value in parts.items():
            self.log(f"pretrain/{name}_loss", value, batch_size=len(batch["qa"]))
        return loss

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(
            self.parameters(), lr=float(self.optim["lr"]), weight_decay=float(self.optim["weight_decay"])
        )
        scheduler = warmup_cosine(optimizer, int(self.optim["warmup_steps"]), int(self.trainer.max_steps))
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}

    # ---- answering -----------------------------------------------------------------------------------------
    def generate(self, batch: dict[str, Any], questions: list[str], max_new_tokens: int = 16) -> list[str]:
        return generate(self.vlm, batch, questions, max_new_tokens)

    @torch.no_grad()
    def exact_match(self, views: GroundedViews, qas: list[QA], batch_size: int = 32) -> dict[str, float]:
        """Per kind (and ``all``), the share of single-turn questions whose every answer token is the most likely."""
        was_training = self.training
        self.eval()
        hits: dict[str, list[bool]] = defaultdict(list)
        dataset = Conversations(views, [[qa] for qa in qas])
        for start in range(0, len(qas), batch_size):
            chunk = [dataset[k] for k in range(start, min(start + batch_size, len(qas)))]
            batch = {k: (v.to(self.device) if torch.is_tensor(v) else v) for k, v in collate(chunk).items()}
            tokens = {k: v.to(self.device) for k, v in self.sequences(batch["qa"]).items()}
            predicted = self.logits(batch, tokens["input_ids"], tokens["attention_mask"])[:, :-1].argmax(-1)
            labels = tokens["labels"][:, 1:]
            correct = ((predicted == labels) | (labels == IGNORE_INDEX)).all(-1)
            for item, ok in zip(batch["qa"], correct.tolist(), strict=True):
                hits[item[0].kind].append(ok)
        self.train(was_training)
        scores = {kind: float(np.mean(hits[kind])) for kind in KINDS if hits[kind]}
        scores["all"] = float(np.mean([ok for values in hits.values() for ok in values]))
        return scores

    @torch.no_grad()
    def pointing(self, views: GroundedViews, qas: list[QA], batch_size: int = 32) -> dict[str, float]:
        """Decoded pointing answers: the share naming the right view and the share inside the piece's mask."""
        points = [qa for qa in qas if qa.kind == "point"]
        was_training = self.training
        self.eval()
        right_view, inside = [], []
        dataset = Conversations(views, [[qa] for qa in points])
        for start in track(range(0, len(points), batch_size), description="pointing", transient=True):
            chunk = [dataset[k] for k in range(start, min(start + batch_size, len(points)))]
            batch = {k: (v.to(self.device) if torch.is_tensor(v) else v) for k, v in collate(chunk).items()}
            answers = self.generate(batch, [item[0].question for item in batch["qa"]])
            for item, answer in zip(batch["qa"], answers, strict=True):
                view, hit = in_mask(views, item[0], answer)
                right_view.append(view)
                inside.append(hit)
        self.train(was_training)
        return {"questions": len(points), "right_view": float(np.mean(right_view)), "in_mask": float(np.mean(inside))}

    @torch.no_grad()
    def dense_accuracy(
        self, views: GroundedViews, qas: list[QA], observations: int = 64, batch_size: int = 16
    ) -> dict[str, float]:
        """The dense heads' accuracy on the patches that show furniture, over the first ``observations`` that
        ``qas`` ask about: ``dense_<task>`` per head."""
        was_training = self.training
        self.eval()
        first = {qa.index: qa for qa in reversed(qas)}
        dataset = Conversations(views, [[first[index]] for index in sorted(first)[:observations]])
        hits: dict[str, list[torch.Tensor]] = defaultdict(list)
        for start in range(0, len(dataset), batch_size):
            chunk = [dataset[k] for k in range(start, min(start + batch_size, len(dataset)))]
            batch = {k: (v.to(self.device) if torch.is_tensor(v) else v) for k, v in collate(chunk).items()}
            patches = self.vlm.vision_patches(batch["rgb"])
            for task, target in self.dense_targets(batch).items():
                predicted = self.dense_heads[task](patches).argmax(-1)
                hits[task].append((predicted == target)[target > 0])
        self.train(was_training)
        return {f"dense_{task}": float(torch.cat(h).float().mean()) for task, h in hits.items()}

    @torch.no_grad()
    def piece_attention(self, views: GroundedViews, qas: list[QA], batch_size: int = 32) -> dict[str, float]:
        """Of the single-turn :data:`GROUNDED_KINDS` questions, the share whose :data:`GROUNDING_HEAD` attention at
        the position that predicts the answer's first token is largest on an image token holding part of the named
        piece (``piece_attention``), and the share of image tokens that hold part of it (``piece_attention_chance``,
        what an attention blind to the question reaches on average)."""
        grounded = [qa for qa in qas if qa.kind in GROUNDED_KINDS]
        language_model = self.vlm.model.model.language_model
        implementation = language_model.config._attn_implementation
        self.vlm.model.set_attn_implementation("eager")
        was_training = self.training
        self.eval()
        hits, chance = [], []
        dataset = Conversations(views, [[qa] for qa in grounded])
        for start in range(0, len(grounded), batch_size):
            chunk = [dataset[k] for k in range(start, min(start + batch_size, len(grounded)))]
            batch = {k: (v.to(self.device) if torch.is_tensor(v) else v) for k, v in collate(chunk).items()}
            tokens = {k: v.to(self.device) for k, v in self.sequences(batch["qa"]).items()}
            out = language_model(
                inputs_embeds=self.vlm.embed(batch, tokens["input_ids"]),
                attention_mask=tokens["attention_mask"],
                output_attentions=True,
            )
            query = (tokens["grounding_slot"] >= 0).long().argmax(-1)
            rows = torch.arange(len(query), device=query.device)
            attended, target = self._head_on_pieces(batch, tokens, out.attentions[-1], rows, query)
            hits += (target.gather(-1, attended.argmax(-1, keepdim=True))[:, 0] > 0).tolist()
            chance += (target > 0).float().mean(-1).tolist()
        self.vlm.model.set_attn_implementation(implementation)
        self.train(was_training)
        return {"piece_attention": float(np.mean(hits)), "piece_attention_chance": float(np.mean(chance))}

    def load_hf(self, folder: Path) -> None:
        """Start from the VLM weights of a -hf folder that :meth:`save_hf` wrote (continued pretraining; the dense
        heads keep their fresh initialisation). Refuses a folder of another architecture or vocabulary."""
        from transformers import AutoTokenizer, InternVLForConditionalGeneration

        tokenizer = AutoTokenizer.from_pretrained(folder, local_files_only=True, trust_remote_code=False)
        if tokenizer.get_vocab() != self.vlm.tokenizer.get_vocab():
            raise ValueError(
                f"{folder}'s tokenizer has another vocabulary than this VLM's: not a beacon tiny VLM of it"
            )
        source = InternVLForConditionalGeneration.from_pretrained(folder, local_files_only=True).state_dict()
        target = self.vlm.model.state_dict()
        mismatched = sorted(
            k
            for k in source.keys() | target.keys()
            if k not in source or k not in target or source[k].shape != target[k].shape
        )
        if mismatched:
            raise ValueError(
                f"{folder} has another architecture than pretrain.vlm ({len(mismatched)} tensors differ, e.g. "
                f"{mismatched[0]}): set pretrain.vlm to its card's architecture"
            )
        self.vlm.model.load_state_dict(source)

    def save_hf(self, folder: Path) -> None:
        """The VLM as a transformers -hf InternVL folder (safetensors weights, config, tokenizer)."""
        folder.mkdir(parents=True, exist_ok=True)
        self.vlm.model.save_pretrained(folder, safe_serialization=True)
        self.vlm.tokenizer.save_pretrained(folder)


def majority(qas: list[QA]) -> dict[str, float]:
    """Per kind, the share of questions answered by that kind's most common answer: the chance level that knowing
    only the question's form reaches (pointing: the most common answer text, a near-zero level)."""
    by_kind: dict[str, list[str]] = defaultdict(list)
    for qa in qas:
        by_kind[qa.kind].append(qa.answer)
    return {kind: max(answers.count(a) for a in set(answers)) / len(answers) for kind, answers in by_kind.items()}


class QACurve(Curve):
    """Along training, on held-out views and questions: :meth:`VLMPretraining.exact_match` by kind, the decoded
    pointing (``point_in_mask``, ``point_right_view``), :meth:`VLMPretraining.dense_accuracy` and
    :meth:`VLMPretraining.piece_attention`."""

    def __init__(self, views: GroundedViews, qas: list[QA], every_n_steps: int) -> None:
        super().__init__(every_n_steps)
        self.views, self.qas = views, qas

    def measure(self, module: VLMPretraining) -> dict[str, float]:
        pointing = module.pointing(self.views, self.qas)
        return {
            **module.exact_match(self.views, self.qas),
            "point_in_mask": pointing["in_mask"],
            "point_right_view": pointing["right_view"],
            **module.dense_accuracy(self.views, self.qas),
            **module.piece_attention(self.views, self.qas),
        }

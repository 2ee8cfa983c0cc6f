"""Grounding probe: can the instruction-conditioned fusion ground landmark references when its inputs are easy?

The full model has to learn three things at once from scratch: image features that say "red" and "sofa" in BEV,
instruction states that say which object is meant, and the fusion that matches the two. This probe takes the
first two away: F_BEV is the lifted raw colour of the views plus an obstacle and a coverage channel (computed once
per observation, no learning), and the instruction is read by a small bidirectional transformer over word
embeddings. Only a 3×3 conv stem on F_BEV, that text encoder and beacon's registered ``fusion=xattn``
(:class:`~beacon.models.fusion.xattn.CrossAttentionFusion`) train, with ``loss=region_bce``. The score is
beacon's GeoAcc on the val split, per family, beside the random-object chance level.

If the probe grounds, the fusion and the data can; the full model's failure is then in what it feeds the fusion.

    python experiments/grounding/probe.py --steps 1500              # colour + geometry in F_BEV
    python experiments/grounding/probe.py --steps 1500 --no-colour  # geometry only: what no colour can reach
    python experiments/grounding/probe.py --fusion referent --referent-weight 1   # + referent supervision
    python experiments/grounding/probe.py --fusion referent --referent-weight 1 --object-colour --heights \
        --dilations 1 2 4                                           # + category cues: height bands, a 3 m stem
    python experiments/grounding/probe.py ... --stem-channels 96 --train-eval 1200 --save probe.pt
                                             # a wider stem; score 1200 train samples too; keep the weights
    python experiments/grounding/probe.py ... --categories   # + the simulator's category labels (an oracle input)
    python experiments/grounding/probe.py ... --match-scale 8   # a sharper referent match (learns much faster)
    python experiments/grounding/probe.py ... --text tiny_vlm   # the tiny VLM's causal language model reads the words
    python experiments/grounding/probe.py --fusion convfuser ...  # the paper's decoder
    python experiments/grounding/probe.py --fusion convfuser_second ...  # with BEVFusion's SECOND backbone
    python experiments/grounding/probe.py --fusion convfuser --fused-referent --referent-weight 1 ...
                                             # the paper's decoder, its fused features told where the named object is
    python experiments/grounding/probe.py --fusion convfuser --normalize-bev ...  # F_BEV BatchNormed before the fuser
    python experiments/grounding/probe.py --fusion convfuser --nav-start-size 1 ...  # the NAV map from one seed cell
    python experiments/grounding/probe.py --fusion convfuser --coordinates ...  # the cells' bearings in the fuser
"""

from __future__ import annotations

import argparse
import json
import re
import time
from itertools import pairwise
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from torch import nn
from tqdm import tqdm
from transformers import Qwen2Model

from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.geometry import BEVGrid, unproject_depth
from beacon.metrics.chance import random_object
from beacon.metrics.evaluation import _breakdown, corrupted_diagnostic, swap_diagnostic
from beacon.metrics.located import located_share, located_xy
from beacon.metrics.navigation import per_sample, summarise
from beacon.models.composed import instantiate_with
from beacon.models.fusion.referent import ReferentFusion
from beacon.models.fusion.xattn import CrossAttentionFusion
from beacon.models.head.grid_argmax import argmax_xy
from beacon.models.image_branch.lift import lift_to_bev
from beacon.models.kinds import FusionOutput, HeadOutput
from beacon.models.loss.referent_cross_entropy import referent_loss
from beacon.models.loss.region_bce import RegionBCELoss, naming_loss
from beacon.models.vlm.tiny import language_config
from beacon.models.vlm.tokenizer import NAV_TOKEN, build_tokenizer
from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS, first_named_category

CONF = Path(__file__).resolve().parents[2] / "conf"
#: Lifted channels: mean R, G, B of the pixels landing in the cell, the fraction of them above OBSTACLE_M,
#: whether any pixel landed there, (``--object-colour``) the mean R, G, B of the pixels above OBSTACLE_M only,
#: (``--heights``) the fraction of the cell's pixels in each height band between HEIGHT_EDGES_M and (``--walls``)
#: the fraction above WALL_M, lifted up to WALLS_Z_MAX_M instead of Z_MAX_M: no furniture of the catalogue is taller
#: than WALL_M (wardrobes reach 2.1 m) and the walls reach the ceiling at 2.6 m, so only walls have such points;
#: and, lifted only for ``--categories`` (generator procedural-6 and later), the fraction of the cell's pixels that
#: show each catalogue category (the simulator's own labels: an oracle, not something a model could see).
CHANNELS = 5
OBJECT_CHANNELS = 3
OBSTACLE_M = 0.3
HEIGHT_EDGES_M = (0.3, 0.6, 0.9, 1.2, 1.6, 2.4)
HEIGHT_CHANNELS = len(HEIGHT_EDGES_M) - 1
WALL_M = 2.15
Z_MAX_M = 2.0
WALLS_Z_MAX_M = 2.5
CATEGORY_CHANNELS = len(CATEGORIES)
FIRST_CATEGORY = CHANNELS + OBJECT_CHANNELS + HEIGHT_CHANNELS + 1  # after the wall channel


def paper_decoder(name: str):
    """The paper's decoder ``fusion=<name>`` (convfuser or convfuser_second) from its conf/model/fusion/ file, built
    as the model builder builds it (:func:`~beacon.models.composed.instantiate_with`) from the other fusions'
    positional arguments. The probe's 0.2 m grid is the tiny preset's working grid (``work_stride`` 2 on its 0.1 m
    label grid), so it decodes at ``work_stride`` 1."""
    node = OmegaConf.load(CONF / "model" / "fusion" / f"{name}.yaml")
    if "work_stride" in node:
        node.work_stride = 1

    def build(bev_channels: int, nav_dim: int, grid_size: int, grid_extent_m: float, grid_cell_m: float, **extra):
        context = {"bev_channels": bev_channels, "nav_dim": nav_dim, "grid_size": grid_size}
        context |= {"grid_extent_m": grid_extent_m, "grid_cell_m": grid_cell_m}
        return instantiate_with(OmegaConf.merge(node, extra), context)

    return build


#: The registered fusion components the probe can train (``--fusion``).
FUSIONS = {
    "xattn": CrossAttentionFusion,
    "referent": ReferentFusion,
    "convfuser": paper_decoder("convfuser"),
    "convfuser_second": paper_decoder("convfuser_second"),
}


def lift_observation_features(batch: dict, grid: BEVGrid, stride: int = 1, z_max: float = Z_MAX_M) -> torch.Tensor:
    """rgb, depth, intrinsics, cam_to_agent of a batch -> (B, 14, G, G) lifted colour, obstacle fraction, coverage,
    the obstacle pixels' colour (0 where a cell has none), the height-band fractions and the fraction above WALL_M,
    from the points up to ``z_max`` and feature maps at ``stride`` (the pixels' mean over each stride × stride
    block; the tiny CNN's stride is 4); with the batch's ``category`` maps (B, V, H, W) uint8 (0 = none, k =
    CATEGORIES[k − 1]), CATEGORY_CHANNELS more: the fraction of the cell's pixels of each category."""
    rgb = batch["rgb"].float().flatten(0, 1) / 255.0  # (B·V, 3, H, W)
    points = unproject_depth(batch["depth"].float(), batch["intrinsics"], batch["cam_to_agent"])
    height = points[..., 2].flatten(0, 1)[:, None]  # (B·V, 1, H, W)
    obstacle = (height > OBSTACLE_M).float()
    bands = torch.cat([((height >= lo) & (height < hi)).float() for lo, hi in pairwise(HEIGHT_EDGES_M)], dim=1)
    wall = (height > WALL_M).float()
    features = [rgb, obstacle, torch.ones_like(obstacle), rgb * obstacle, bands, wall]
    if "category" in batch:
        one_hot = nn.functional.one_hot(batch["category"].long().flatten(0, 1), CATEGORY_CHANNELS + 1)
        features.append(one_hot[..., 1:].permute(0, 3, 1, 2).float())
    features = torch.cat(features, dim=1)
    if stride > 1:
        features = nn.functional.avg_pool2d(features, stride)
    z_range = (-0.1, z_max)
    lifted = lift_to_bev(features, batch["depth"], batch["intrinsics"], batch["cam_to_agent"], grid, z_range)
    fraction = lifted[:, 3:4]
    object_colour = torch.where(fraction > 0, lifted[:, 5:8] / fraction.clamp_min(1e-6), torch.zeros_like(fraction))
    return torch.cat([lifted[:, :5], object_colour, lifted[:, 8:]], dim=1)


def load_split(
    root: str,
    split: str,
    grid: BEVGrid,
    limit: int | None,
    stride: int,
    z_max: float = Z_MAX_M,
    categories: bool = False,
) -> dict:
    """Every sample of ``split`` with its observation's lifted features (each observation lifted once; with
    ``categories``, the category channels too)."""
    dataset = open_split(root, split)
    count = len(dataset) if limit is None else min(limit, len(dataset))
    bev, owner, samples, last = [], [], [], None
    for index in tqdm(range(count), desc=f"lifting {split}", leave=False):
        sample = dataset[index]
        observation = dataset.locate(index)[0]
        if observation != last:
            batch = collate([sample])
            if categories:
                if sample["category"] is None:
                    raise SystemExit(f"{root} stores no category maps (generator procedural-6 and later): rebuild it")
                batch["category"] = torch.from_numpy(sample["category"])[None]
            bev.append(lift_observation_features(batch, grid, stride, z_max)[0].half())
            last = observation
        owner.append(len(bev) - 1)
        samples.append(
            {
                k: sample[k]
                for k in (
                    "instruction",
                    "target_xy",
                    "family",
                    "relation",
                    "alternatives",
                    "counterfactual",
                    "corrupted",
                    "referred_xy",
                )
            }
        )
        samples[-1]["region_mask"] = torch.from_numpy(sample["region_mask"])
        samples[-1]["traversable"] = torch.from_numpy(sample["traversable"])
    return {"bev": torch.stack(bev), "owner": torch.tensor(owner), "samples": samples}


def rounded(scores: dict) -> dict:
    """Scores (nested dicts of numbers) rounded to 2 decimals for the progress log."""
    return {k: rounded(v) if isinstance(v, dict) else round(v, 2) for k, v in scores.items()}


def subset(data: dict, count: int) -> dict:
    """The first ``count`` samples of a loaded split, with the lifted observations they own."""
    owner = data["owner"][:count]
    return {"bev": data["bev"][: int(owner.max()) + 1], "owner": owner, "samples": data["samples"][:count]}


def named_object_visibility(data: dict, grid: BEVGrid, radius_m: float = 0.5, raised: float = 0.2) -> dict:
    """Over the landmark samples: the share (%) whose lifted F_BEV has, among the cells within ``radius_m`` of the
    first named object's centre, at least one (``any``) or at least a quarter (``quarter``) in which more than a
    ``raised`` fraction of the lifted points lie above OBSTACLE_M — is the object there to be found?"""
    centres = grid.cell_centers()  # (G, G, 2)
    shares = []
    for k, sample in enumerate(data["samples"]):
        if not sample["referred_xy"]:
            continue
        near = ((centres - torch.tensor(sample["referred_xy"][0])) ** 2).sum(-1) <= radius_m**2
        bev = data["bev"][data["owner"][k]].float()
        shares.append(float(((bev[3] * bev[4])[near] > raised).float().mean()) if near.any() else 0.0)
    if not shares:
        return {"count": 0}
    share = torch.tensor(shares)
    return {
        "count": len(shares),
        "any": 100 * float((share > 0).float().mean()),
        "quarter": 100 * float((share >= 0.25).float().mean()),
    }


def rule_located(data: dict, grid: BEVGrid, categories: bool, share: float = 0.2) -> dict:
    """A hand-written selector on the lifted channels, nothing learnt: over the landmark samples, the share (%) in
    which it picks a cell within 1 m of the first named object, and the count. Candidates are the cells whose share
    of the named category's pixels (``categories``: the oracle channels) or of raised pixels (otherwise) exceeds
    ``share``; the pick is the candidate whose obstacle pixels' colour is nearest the colour word before the
    category (Euclidean RGB against the catalogue colour), or without one the candidate with the largest category
    share. Without ``categories`` only samples with a colour word count. How well do these inputs allow selection?"""
    centres = grid.cell_centers()  # (G, G, 2)
    names = [c.name for c in CATEGORIES]
    hits = []
    for k, sample in enumerate(data["samples"]):
        name = first_named_category(sample["instruction"]) if sample["referred_xy"] else None
        if name is None:
            continue
        word = re.search(rf"(\w+) {name}\b", sample["instruction"])
        colour = word.group(1) if word and word.group(1) in COLOURS else None
        if colour is None and not categories:
            continue
        bev = data["bev"][data["owner"][k]].float()
        strength = bev[FIRST_CATEGORY + names.index(name)] if categories else bev[3]
        candidates = strength > share
        if not candidates.any():
            candidates = strength > 0
        score = strength
        if colour is not None:  # the nearer the colour, the higher
            score = -(bev[CHANNELS : CHANNELS + OBJECT_CHANNELS] - torch.tensor(COLOURS[colour])[:, None, None]).norm(
                dim=0
            )
        score = torch.where(candidates, score, torch.full_like(score, -torch.inf))
        near = ((centres - torch.tensor(sample["referred_xy"][0])) ** 2).sum(-1) <= 1.0
        hits.append(bool(candidates.any()) and bool(near.flatten()[torch.argmax(score)]))
    return {"located": 100 * sum(hits) / max(1, len(hits)), "count": len(hits)}


class TextEncoder(nn.Module):
    """Word embeddings + a bidirectional transformer; the [NAV] token's state is the summary.
    ids (B, T) -> nav (B, D), hidden (B, T, D), mask (B, T) bool."""

    def __init__(self, vocabulary: int, width: int = 128, layers: int = 2, heads: int = 4) -> None:
        super().__init__()
        self.embed = nn.Embedding(vocabulary, width)
        self.position = nn.Embedding(64, width)
        layer = nn.TransformerEncoderLayer(width, heads, 2 * width, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers)

    def forward(self, ids: torch.Tensor, mask: torch.Tensor, nav_index: torch.Tensor):
        x = self.embed(ids) + self.position(torch.arange(ids.shape[1]))[None]
        hidden = self.encoder(x, src_key_padding_mask=~mask)
        return hidden[torch.arange(len(ids)), nav_index], hidden, mask


class LanguageModelText(nn.Module):
    """The tiny VLM's language model (Qwen2: causal attention, rotary positions; ``vlm=tiny``'s shapes) on the words
    alone, random init. ids (B, T) -> nav (B, D), hidden (B, T, D), mask (B, T) bool."""

    def __init__(self, vocabulary: int, width: int = 256, layers: int = 2, heads: int = 4) -> None:
        super().__init__()
        self.model = Qwen2Model(language_config(width, layers, heads, vocabulary))

    def forward(self, ids: torch.Tensor, mask: torch.Tensor, nav_index: torch.Tensor):
        hidden = self.model(input_ids=ids, attention_mask=mask.long()).last_hidden_state
        return hidden[torch.arange(len(ids)), nav_index], hidden, mask


TEXT_ENCODERS = {"encoder": TextEncoder, "tiny_vlm": LanguageModelText}


class Probe(nn.Module):
    """lifted F_BEV (B, 14 or 28, G, G) + instruction ids -> HeadOutput (heatmap logits (B, G, G), the referent).

    The stem is a 3×3 conv then one ReLU + 3×3 conv per entry of ``dilations`` (``(1,)``: two convolutions, a
    receptive field of 5 cells = 1 m; ``(1, 2, 4)``: 15 cells = 3 m, wide enough to see a sofa's whole footprint)."""

    def __init__(
        self,
        vocabulary: int,
        grid: BEVGrid,
        colour: bool,
        fusion: str,
        object_colour: bool = False,
        heights: bool = False,
        walls: bool = False,
        categories: bool = False,
        dilations: tuple[int, ...] = (1,),
        width: int = 128,
        bev_channels: int = 32,
        match_scale: float | None = None,
        text: str = "encoder",
        fused_referent: bool = False,
        nav_start_size: int | None = None,
        normalize_bev: bool = False,
        coordinates: bool = False,
        name_referent: bool = False,
    ):
        super().__init__()
        self.colour = colour
        self.inputs = list(range(CHANNELS))
        self.inputs += list(range(CHANNELS, CHANNELS + OBJECT_CHANNELS)) if object_colour else []
        first_band = CHANNELS + OBJECT_CHANNELS
        self.inputs += list(range(first_band, first_band + HEIGHT_CHANNELS)) if heights else []
        self.inputs += [first_band + HEIGHT_CHANNELS] if walls else []
        self.inputs += list(range(FIRST_CATEGORY, FIRST_CATEGORY + CATEGORY_CHANNELS)) if categories else []
        stem = [nn.Conv2d(len(self.inputs), bev_channels, 3, padding=1)]
        for dilation in dilations:
            stem += [nn.ReLU(), nn.Conv2d(bev_channels, bev_channels, 3, padding=dilation, dilation=dilation)]
        self.stem = nn.Sequential(*stem)
        self.text = TEXT_ENCODERS[text](vocabulary, width)
        options = {} if match_scale is None else {"match_scale": match_scale}  # fusion=referent's only
        options |= {"fused_referent": True} if fused_referent else {}  # fusion=convfuser's only
        options |= {"start_size": nav_start_size} if nav_start_size is not None else {}  # the paper's decoders' only
        options |= {"normalize_bev": True} if normalize_bev else {}  # the paper's decoders' only
        options |= {"coordinates": True} if coordinates else {}  # fusion=convfuser's only
        options |= {"name_referent": True} if name_referent else {}  # fusion=convfuser's only
        self.fusion = FUSIONS[fusion](bev_channels, width, grid.size, grid.extent_m, grid.cell_m, **options)

    def forward(self, bev: torch.Tensor, ids: torch.Tensor, mask: torch.Tensor, nav_index: torch.Tensor):
        if not self.colour:  # zero R, G, B and the obstacle pixels' colour
            keep = torch.ones(bev.shape[1], dtype=bev.dtype, device=bev.device)
            keep[[0, 1, 2, CHANNELS, CHANNELS + 1, CHANNELS + 2]] = 0
            bev = bev * keep[None, :, None, None]
        bev = bev[:, self.inputs]
        nav, hidden, mask = self.text(ids, mask, nav_index)
        fused = self.fusion(self.stem(bev), nav, hidden, mask)
        if isinstance(fused, FusionOutput):
            return HeadOutput("heatmap", logits=fused.logits, referent=fused.referent, named=fused.named)
        return HeadOutput("heatmap", logits=fused)


def located_by_category(located: torch.Tensor, samples: list[dict]) -> dict:
    """Per category of the first named object: {"located": % of slot-0 locations within 1 m of it, "count": n}."""
    names = [first_named_category(s["instruction"]) if s["referred_xy"] else None for s in samples]
    out = {}
    for name in sorted({n for n in names if n}):
        referred = [s["referred_xy"] if n == name else None for s, n in zip(samples, names, strict=True)]
        out[name] = {"located": located_share(located, referred, 1.0), "count": names.count(name)}
    return out


def tokenize(tokenizer, instructions: list[str]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    rows = [
        tokenizer(t, add_special_tokens=False)["input_ids"] + [tokenizer.convert_tokens_to_ids(NAV_TOKEN)]
        for t in instructions
    ]
    length = max(len(r) for r in rows)
    ids = torch.tensor([r + [tokenizer.pad_token_id] * (length - len(r)) for r in rows])
    mask = torch.tensor([[True] * len(r) + [False] * (length - len(r)) for r in rows])
    return ids, mask, torch.tensor([len(r) - 1 for r in rows])


def batch_of(data: dict, rows: list[int], tokenizer, instructions: list[str] | None = None):
    samples = [data["samples"][r] for r in rows]
    ids, mask, nav = tokenize(tokenizer, instructions or [s["instruction"] for s in samples])
    bev = data["bev"][data["owner"][rows]].float()
    return bev, ids, mask, nav, samples


def predict(
    model: Probe, data: dict, tokenizer, grid: BEVGrid, probe: str | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 2) predictions on every sample and (N, 2) where the fusion locates referent slot 0 (NaN without a
    referent); with ``probe`` ("counterfactual" / "corrupted") under that sample's re-asked instruction instead
    (NaN rows for samples without one)."""
    samples = data["samples"]
    rows = [k for k, s in enumerate(samples) if probe is None or s[probe]]
    pred = torch.full((len(samples), 2), float("nan"))
    located = torch.full((len(samples), 2), float("nan"))
    model.eval()
    with torch.no_grad():
        for start in range(0, len(rows), 64):
            chunk = rows[start : start + 64]
            words = None if probe is None else [samples[k][probe]["instruction"] for k in chunk]
            bev, ids, mask, nav, _ = batch_of(data, chunk, tokenizer, words)
            output = model(bev, ids, mask, nav)
            pred[chunk] = argmax_xy(output.logits, grid).float()
            if output.referent is not None:
                located[chunk] = located_xy(output.referent)[:, 0].float()
    model.train()
    return pred, located


def evaluate(model: Probe, data: dict, tokenizer, grid: BEVGrid) -> dict:
    """GeoAcc (all and per family), random-object chance, follows_swap, the corrupted-reference drop and, for a
    fusion with a referent, ``located_1m``: how often its slot 0 lies within 1 m of the first referred object, and
    that share per category of the object (``located_by_category``)."""
    samples = data["samples"]
    target = torch.tensor(np.stack([s["target_xy"] for s in samples]))
    traversable = torch.stack([s["traversable"] for s in samples])
    pred, located = predict(model, data, tokenizer, grid)
    result = {
        "pred": pred,
        "swap_pred": predict(model, data, tokenizer, grid, "counterfactual")[0],
        "corrupted_pred": predict(model, data, tokenizer, grid, "corrupted")[0],
        "swap_target": torch.tensor(
            [s["counterfactual"]["target_xy"] if s["counterfactual"] else [float("nan")] * 2 for s in samples]
        ),
        "target": target,
        "traversable": traversable,
        "alternatives": [s["alternatives"] for s in samples],
    }
    hits = per_sample(result["pred"], target, traversable, grid)
    out = {"all": summarise(hits)["geo_acc_mean"]}
    for family, block in _breakdown(hits, [s["family"] for s in samples]).items():
        out[family] = block["geo_acc_mean"]
    chance = random_object(result, grid)
    out["random_object"] = chance["geo_acc_mean"] if chance else float("nan")
    out["follows_swap"] = swap_diagnostic(result, grid).get("follows_swap", float("nan"))
    out["corrupted_drop"] = corrupted_diagnostic(result, grid).get("drop", float("nan"))
    if not located.isnan().all():
        out["located_1m"] = located_share(located, [s["referred_xy"] for s in samples], 1.0)
        out["located_by_category"] = located_by_category(located, samples)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default="data/procedural")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--train-limit", type=int, default=None)
    parser.add_argument("--fusion", choices=sorted(FUSIONS), default="xattn")
    parser.add_argument("--families", nargs="+", default=None, help="train on these families only (val: all)")
    parser.add_argument("--no-colour", action="store_true", help="zero the colour channels of F_BEV")
    parser.add_argument("--object-colour", action="store_true", help="add the obstacle pixels' colour to F_BEV")
    parser.add_argument("--heights", action="store_true", help="add the height-band fractions to F_BEV")
    parser.add_argument(
        "--walls", action="store_true", help=f"lift up to {WALLS_Z_MAX_M} m and add the fraction above {WALL_M} m"
    )
    parser.add_argument(
        "--categories", action="store_true", help="add the simulator's per-cell category fractions (an oracle)"
    )
    parser.add_argument("--dilations", type=int, nargs="+", default=[1], help="the stem's convolutions after the first")
    parser.add_argument("--stem-channels", type=int, default=32, help="the stem's width (F_BEV channels)")
    parser.add_argument("--stride", type=int, default=1, help="lift feature maps at this stride (tiny CNN: 4)")
    parser.add_argument(
        "--referent-weight", type=float, default=0.0, help="supervise fusion=referent's referent (loss.referent_weight)"
    )
    parser.add_argument(
        "--match-scale", type=float, default=None, help="fusion=referent's match_scale (default 1/sqrt(channels))"
    )
    parser.add_argument(
        "--fused-referent",
        action="store_true",
        help="fusion=convfuser: locate the first named object from the fused features (for --referent-weight)",
    )
    parser.add_argument(
        "--nav-start-size",
        type=int,
        default=None,
        help="the paper's decoders: the NAV->BEV projection's seed grid, cells a side (conf: 8)",
    )
    parser.add_argument(
        "--normalize-bev",
        action="store_true",
        help="the paper's decoders: BatchNorm F_BEV before the fuser concatenates it with the NAV map",
    )
    parser.add_argument(
        "--coordinates",
        action="store_true",
        help="fusion=convfuser: the cells' coordinate channels in the fuser's concatenation (beyond the paper)",
    )
    parser.add_argument(
        "--name-weight",
        type=float,
        default=0.0,
        help="fusion=convfuser: [NAV] names the first referred object's category and colour (loss.naming_weight)",
    )
    parser.add_argument(
        "--region-weight", type=float, default=1.0, help="the region BCE's weight (0: train the referent alone)"
    )
    parser.add_argument(
        "--train-eval", type=int, default=0, help="also score the first N train samples (does the probe underfit?)"
    )
    parser.add_argument(
        "--text",
        choices=sorted(TEXT_ENCODERS),
        default="encoder",
        help="the instruction's reader: a bidirectional encoder, or the tiny VLM's causal language model (words only)",
    )
    parser.add_argument("--text-width", type=int, default=128, help="the instruction reader's width")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="write the scores as JSON here")
    parser.add_argument("--save", default=None, help="write the trained probe's state dict here (torch.save)")
    parser.add_argument("--load", default=None, help="start from a --save'd state dict (with --steps 0: only score it)")
    args = parser.parse_args()
    if args.match_scale is not None and args.fusion != "referent":
        parser.error("--match-scale needs --fusion referent")
    for flag, value in (("--nav-start-size", args.nav_start_size), ("--normalize-bev", args.normalize_bev)):
        if value not in (None, False) and not args.fusion.startswith("convfuser"):
            parser.error(f"{flag} needs --fusion convfuser or convfuser_second")
    named = ("--name-weight", args.name_weight > 0)
    for flag, value in (("--fused-referent", args.fused_referent), ("--coordinates", args.coordinates), named):
        if value and args.fusion != "convfuser":
            parser.error(f"{flag} needs --fusion convfuser")
    if args.referent_weight and not (args.fusion == "referent" or args.fused_referent):
        parser.error(
            "--referent-weight needs a fusion that locates the named objects: referent, or convfuser --fused-referent"
        )

    torch.manual_seed(args.seed)
    grid = BEVGrid(6.4, 0.2)
    z_max = WALLS_Z_MAX_M if args.walls else Z_MAX_M
    tokenizer = build_tokenizer()
    train, val = (
        load_split(args.root, "train", grid, args.train_limit, args.stride, z_max, args.categories),
        load_split(args.root, "val", grid, None, args.stride, z_max, args.categories),
    )
    if args.families:
        train["rows"] = [k for k, s in enumerate(train["samples"]) if s["family"] in args.families]
    model = Probe(
        len(tokenizer),
        grid,
        not args.no_colour,
        args.fusion,
        object_colour=args.object_colour,
        heights=args.heights,
        walls=args.walls,
        categories=args.categories,
        dilations=tuple(args.dilations),
        bev_channels=args.stem_channels,
        match_scale=args.match_scale,
        text=args.text,
        width=args.text_width,
        fused_referent=args.fused_referent,
        nav_start_size=args.nav_start_size,
        normalize_bev=args.normalize_bev,
        coordinates=args.coordinates,
        name_referent=args.name_weight > 0,
    )
    if args.load:
        model.load_state_dict(torch.load(args.load))
    seen = subset(train, args.train_eval) if args.train_eval else None

    def score(step: int, **extra) -> dict:
        scores = {"step": step, **extra, **evaluate(model, val, tokenizer, grid)}
        return scores | ({"train": evaluate(model, seen, tokenizer, grid)} if seen is not None else {})

    region_loss = RegionBCELoss(pos_weight=10.0)
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.01)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, args.lr, total_steps=max(1, args.steps), pct_start=0.05)
    generator = torch.Generator().manual_seed(args.seed)
    start, history = time.time(), []
    for step in tqdm(range(args.steps), desc="probe"):
        pool = train.get("rows", range(len(train["samples"])))
        rows = [pool[k] for k in torch.randint(len(pool), (args.batch,), generator=generator).tolist()]
        bev, ids, mask, nav, samples = batch_of(train, rows, tokenizer)
        output = model(bev, ids, mask, nav)
        loss = args.region_weight * region_loss(
            output, {"region_mask": torch.stack([s["region_mask"] for s in samples])}
        )
        if args.name_weight:
            words = {"family": [s["family"] for s in samples], "instruction": [s["instruction"] for s in samples]}
            loss = loss + args.name_weight * naming_loss(output.named, words)
        if args.referent_weight:
            referred = [s["referred_xy"] for s in samples]
            loss = loss + args.referent_weight * referent_loss(
                output.referent, referred, region_loss.referent_sigma_m, grid.extent_m
            )
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        schedule.step()
        if (step + 1) % max(1, args.steps // 3) == 0 or step + 1 == args.steps:
            history.append(score(step + 1, loss=loss.item()))
            tqdm.write(json.dumps(rounded(history[-1])))
    if not history:  # --steps 0: score the loaded (or freshly initialised) probe
        history.append(score(0))
    result = {
        "args": vars(args),
        "seconds": round(time.time() - start, 1),
        "named_object_visible": named_object_visibility(val, grid),
        "rule_located": {"colour": rule_located(val, grid, categories=False)}
        | ({"colour_and_category": rule_located(val, grid, categories=True)} if args.categories else {}),
        "history": history,
    }
    print(json.dumps(result["history"][-1]), f"{result['seconds']} s")
    if args.save:
        Path(args.save).parent.mkdir(parents=True, exist_ok=True)
        torch.save(model.state_dict(), args.save)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

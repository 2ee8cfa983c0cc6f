"""Synthetic binding check: can a fusion mark the cells whose category the instruction names, when the BEV features
are the categories themselves?

Each sample is a G × G grid (the probe's: 64 cells of 0.2 m) holding ``--objects`` axis-aligned boxes of
distinct categories out of ``--categories``, given to the fusion as one-hot category channels (B, K, G, G); the
"instruction" is one of the present categories, read by a learnt embedding (B, D). The target region is the named
box's cells, moved ``--offset`` cells along +x (``--relation forward``) or away from the agent at the grid's centre
(``behind``, as the benchmark's landmark relations are taken from the agent's point of view). Trained with the
region BCE (pos_weight 10) as the probe; scored on a fixed held-out set by whether the argmax cell lies in the
target region (``hit``, %), and for ``--offset 0`` whether it lies in some other box (``other_box``, %: picking a
box without reading the words gives ``hit`` about 100 / objects). Usage::

    python experiments/grounding/binding.py --fusion convfuser --out experiments/grounding/binding_runs/convfuser.json
    python experiments/grounding/binding.py --fusion referent ...   # the dot-product fusion, for comparison
    python experiments/grounding/binding.py --fusion convfuser --offset 5 ...  # the target 1 m beyond the box
    python experiments/grounding/binding.py --fusion convfuser --offset 5 --relation behind ...  # away from the agent
    python experiments/grounding/binding.py --fusion convfuser --colours 6 ...  # colour and category: a twin to tell
    python experiments/grounding/binding.py --fusion convfuser --colours 6 --text encoder ...  # read by a transformer
    python experiments/grounding/binding.py --fusion convfuser --offset 5 --relation any ...  # the move said by a word
    python experiments/grounding/binding.py --fusion convfuser --widths 128 64 ...  # the decoder twice as wide
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch
from torch import nn
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the probe beside this script
from probe import FUSIONS, TextEncoder  # the probe's fusions (the paper's decoders from their conf files) and reader

from beacon.geometry import BEVGrid
from beacon.models.kinds import FusionOutput, HeadOutput
from beacon.models.loss.region_bce import RegionBCELoss

GRID = BEVGrid(6.4, 0.2)  # the probe's grid: 64 cells of 0.2 m a side


#: The relation words of ``relation`` "any" and the (cos, sin) of each one's turn from "behind" (away from the agent).
RELATION_WORDS = ("behind", "in front of", "left of", "right of")
RELATION_TURNS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))


def draw(
    count: int,
    categories: int,
    objects: int,
    offset: int,
    generator: torch.Generator,
    relation: str = "forward",
    colours: int = 0,
):
    """-> features (count, categories + colours, G, G) one-hot, named (count,) int64, hue (count,) int64 (the named
    box's colour; zeros without colours), said (count,) int64 (the relation word's index in RELATION_WORDS with
    ``relation`` "any", else zeros), region (count, G, G) bool, boxes (count, G, G) bool (the cells of any box).
    The region is the named box moved ``offset`` cells along +x (``relation`` "forward") or away from the grid's
    centre, the agent, along the box centre's bearing ("behind": the move rounded to whole cells; a sample whose moved
    box would leave the grid is drawn again); with "any" each sample's relation is drawn from RELATION_WORDS and the
    move turned by its angle from "behind" (the check's rows are x and its columns y, as the agent frame's). With
    ``colours`` C > 0 every box also has one of C colours (channels ``categories`` onwards), and one box shares the
    named box's category in another colour: the words must name both."""
    size = GRID.size
    features = torch.zeros(count, categories + colours, size, size)
    region = torch.zeros(count, size, size, dtype=torch.bool)
    named = torch.zeros(count, dtype=torch.int64)
    hue = torch.zeros(count, dtype=torch.int64)
    said = torch.zeros(count, dtype=torch.int64)
    n = 0
    while n < count:
        features[n] = 0.0
        if colours:
            kinds = torch.randperm(categories, generator=generator)[: objects - 1]
            pick = int(torch.randint(objects - 1, (1,), generator=generator))
            hues = torch.randint(colours, (objects - 1,), generator=generator)
            twin = (int(hues[pick]) + 1 + int(torch.randint(colours - 1, (1,), generator=generator))) % colours
            kinds, hues = torch.cat([kinds, kinds[pick : pick + 1]]), torch.cat([hues, torch.tensor([twin])])
        else:
            kinds = torch.randperm(categories, generator=generator)[:objects]
        placed = []
        room = offset if relation == "forward" else 0  # rows left free for the forward move
        for b, k in enumerate(kinds.tolist()):
            h, w = torch.randint(3, 7, (2,), generator=generator).tolist()
            i = int(torch.randint(0, size - h - room + 1, (1,), generator=generator))
            j = int(torch.randint(0, size - w + 1, (1,), generator=generator))
            features[n, k, i : i + h, j : j + w] = 1.0
            if colours:
                features[n, categories + int(hues[b]), i : i + h, j : j + w] = 1.0
            box = torch.zeros(size, size, dtype=torch.bool)
            box[i : i + h, j : j + w] = True
            placed.append(box)
        if not colours:
            pick = int(torch.randint(objects, (1,), generator=generator))
        named[n], hue[n] = kinds[pick], (hues[pick] if colours else 0)
        cells = placed[pick]
        if relation == "forward":
            region[n] = torch.roll(cells, shifts=offset, dims=0)  # rows are x here: +offset cells forward
            region[n, :offset] = False
        else:
            bearing = cells.nonzero().float().mean(0) - (size - 1) / 2
            if bearing.norm() < 1.0:
                continue
            direction = bearing / bearing.norm()
            if relation == "any":
                said[n] = int(torch.randint(len(RELATION_WORDS), (1,), generator=generator))
                cos, sin = RELATION_TURNS[int(said[n])]
                direction = torch.stack(
                    [cos * direction[0] - sin * direction[1], sin * direction[0] + cos * direction[1]]
                )
            move = torch.round(offset * direction).long()
            moved = cells.nonzero() + move
            if (moved < 0).any() or (moved >= size).any():
                continue
            region[n] = False
            region[n, moved[:, 0], moved[:, 1]] = True
        n += 1
    return features, named, hue, said, region, features[:, :categories].sum(1) > 0


#: The phrase's fixed words ("go to the"), then the [NAV] token; the colour and category words follow them in the
#: text encoder's vocabulary.
LEAD_WORDS = 3
NAV_WORD = LEAD_WORDS


def phrase_ids(
    named: torch.Tensor, hue: torch.Tensor, colours: int, said: torch.Tensor | None = None, categories: int = 0
) -> torch.Tensor:
    """named (B,), hue (B,) -> ids (B, T): "go to the [<colour>] <category> [NAV]", one token per word; colour words
    are ids NAV_WORD + 1 .. NAV_WORD + C, category words the ids after them. With ``said`` (B,) the relation word
    (one token, the ids after the ``categories`` category words) takes the place of "to"."""
    first_category = NAV_WORD + 1 + colours
    lead = torch.arange(LEAD_WORDS).expand(len(named), LEAD_WORDS)
    if said is not None:
        lead = torch.cat([lead[:, :1], first_category + categories + said[:, None], lead[:, 2:]], 1)
    words = [lead]
    words += [NAV_WORD + 1 + hue[:, None]] if colours else []
    words += [first_category + named[:, None], torch.full((len(named), 1), NAV_WORD)]
    return torch.cat(words, 1)


class Binder(nn.Module):
    """features (B, K + C, G, G), named (B,), hue (B,) -> logits (B, G, G): a 3 × 3 conv stem, the words and the
    fusion under test. ``text`` "lookup": F_NAV is the category's learnt embedding (plus the colour's when there are
    colours); "encoder": the phrase of :func:`phrase_ids` read by the probe's transformer, F_NAV its [NAV] state and
    its token states the fusion's ``hidden`` (as the probe and the benchmark give them). With ``relations`` the words
    also say the relation (``said`` (B,), an index in RELATION_WORDS): one more learnt embedding, or one more word."""

    def __init__(
        self,
        fusion: str,
        categories: int,
        colours: int = 0,
        width: int = 128,
        bev_channels: int = 32,
        text: str = "lookup",
        relations: bool = False,
        **options,
    ) -> None:
        super().__init__()
        self.colours, self.categories, self.relations = colours, categories, relations
        self.stem = nn.Conv2d(categories + colours, bev_channels, 3, padding=1)
        if text == "encoder":
            said_words = len(RELATION_WORDS) if relations else 0
            self.reader = TextEncoder(NAV_WORD + 1 + colours + categories + said_words, width)
        else:
            self.words = nn.Embedding(categories, width)
            self.colour_words = nn.Embedding(colours, width) if colours else None
            self.relation_words = nn.Embedding(len(RELATION_WORDS), width) if relations else None
        self.text = text
        self.fusion = FUSIONS[fusion](bev_channels, width, GRID.size, GRID.extent_m, GRID.cell_m, **options)
        self.name_category, self.name_colour = nn.Linear(width, categories), nn.Linear(width, max(colours, 1))

    def naming_loss(self, named: torch.Tensor, hue: torch.Tensor, said: torch.Tensor) -> torch.Tensor:
        """Cross-entropy of linear readouts of F_NAV against the named category and colour (beyond the paper: asks
        the words' summary to keep them)."""
        nav = self.words_of(named, hue, said)[0]
        loss = nn.functional.cross_entropy(self.name_category(nav), named)
        return loss + (nn.functional.cross_entropy(self.name_colour(nav), hue) if self.colours else 0.0)

    def words_of(self, named: torch.Tensor, hue: torch.Tensor, said: torch.Tensor):
        """named (B,), hue (B,), said (B,) -> nav (B, D), hidden (B, T, D), mask (B, T) bool: what the fusion reads."""
        if self.text == "encoder":
            ids = phrase_ids(named, hue, self.colours, said if self.relations else None, self.categories)
            mask = torch.ones_like(ids, dtype=torch.bool)
            return self.reader(ids, mask, torch.full((len(ids),), ids.shape[1] - 1))
        nav = self.words(named)
        if self.colour_words is not None:
            nav = nav + self.colour_words(hue)
        if self.relation_words is not None:
            nav = nav + self.relation_words(said)
        return nav, nav[:, None], torch.ones(len(named), 1, dtype=torch.bool)

    def forward(
        self, features: torch.Tensor, named: torch.Tensor, hue: torch.Tensor, said: torch.Tensor
    ) -> torch.Tensor:
        out = self.fusion(self.stem(features), *self.words_of(named, hue, said))
        return out.logits if isinstance(out, FusionOutput) else out

    @torch.no_grad()
    def nav_spread(self, categories: int) -> float:
        """The share of F_NAV's energy that differs between phrases: over every (category, colour) phrase, the mean
        squared distance of F_NAV from its mean over the phrases divided by its mean squared norm (0: F_NAV says
        nothing of the words; 1: no part common to all phrases), the relation word (with ``relations``) the first of
        RELATION_WORDS throughout. Call in eval mode."""
        hues = max(self.colours, 1)
        named = torch.arange(categories).repeat_interleave(hues)
        hue = torch.arange(hues).repeat(categories) if self.colours else torch.zeros_like(named)
        nav = self.words_of(named, hue, torch.zeros_like(named))[0]
        return ((nav - nav.mean(0)).square().sum(1).mean() / nav.square().sum(1).mean()).item()


def score(model: Binder, held_out: tuple, categories: int) -> dict:
    features, named, hue, said, region, boxes = held_out
    model.eval()
    with torch.no_grad():
        chunks = [
            model(features[s : s + 128], named[s : s + 128], hue[s : s + 128], said[s : s + 128])
            for s in range(0, len(named), 128)
        ]
        spread = model.nav_spread(categories)
    model.train()
    pick = torch.cat(chunks).flatten(1).argmax(1)
    hit = region.flatten(1).gather(1, pick[:, None])[:, 0]
    other = boxes.flatten(1).gather(1, pick[:, None])[:, 0] & ~hit
    return {
        "hit": 100.0 * hit.float().mean().item(),
        "other_box": 100.0 * other.float().mean().item(),
        "nav_spread": round(spread, 5),
    }


def fusion_options(coordinates: bool, widths: list[int] | None) -> dict:
    """The paper's decoders' options from ``--coordinates`` and ``--widths FUSED NAV`` (none: the conf file's)."""
    options = {"coordinates": True} if coordinates else {}
    return options | ({"fused_channels": widths[0], "nav_channels": widths[1]} if widths else {})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fusion", choices=sorted(FUSIONS), default="convfuser")
    parser.add_argument("--categories", type=int, default=8)
    parser.add_argument("--objects", type=int, default=4)
    parser.add_argument("--offset", type=int, default=0, help="the target region this many cells beyond the box")
    parser.add_argument(
        "--relation",
        choices=("forward", "behind", "any"),
        default="forward",
        help="move the target along +x, away from the agent at the centre (a landmark's 'behind'), or per sample "
        "behind / in front of / left of / right of the box, said by a relation word ('any')",
    )
    parser.add_argument(
        "--coordinates", action="store_true", help="fusion=convfuser: the cells' coordinate channels in the fuser"
    )
    parser.add_argument(
        "--colours",
        type=int,
        default=0,
        help="give every box one of this many colours, with a same-category twin of the named box in another",
    )
    parser.add_argument(
        "--text",
        choices=("lookup", "encoder"),
        default="lookup",
        help="F_NAV a learnt embedding of the named words, or a transformer's [NAV] state on the phrase",
    )
    parser.add_argument(
        "--name-weight",
        type=float,
        default=0.0,
        help="add this times the cross-entropy of linear readouts of F_NAV naming the category and colour",
    )
    parser.add_argument(
        "--widths",
        type=int,
        nargs=2,
        default=None,
        metavar=("FUSED", "NAV"),
        help="the paper's decoders: fused_channels and nav_channels (default: their conf file's, 64 and 32)",
    )
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--held-out", type=int, default=512, help="the held-out samples scored")
    parser.add_argument("--out", default=None, help="write the scores as JSON here")
    args = parser.parse_args()
    if args.coordinates and args.fusion != "convfuser":
        parser.error("--coordinates needs --fusion convfuser")
    if args.widths and not args.fusion.startswith("convfuser"):
        parser.error("--widths needs --fusion convfuser or convfuser_second")
    if args.widths and min(args.widths) < 1:
        parser.error("--widths must be at least 1")
    if args.name_weight < 0:
        parser.error("--name-weight must be >= 0")
    if args.steps < 1 or args.held_out < 1:
        parser.error("--steps and --held-out must be at least 1")
    if not 1 <= args.objects <= args.categories:
        parser.error(f"--objects must be between 1 and --categories ({args.categories})")
    if args.colours and (args.colours < 2 or args.objects < 2):
        parser.error("--colours needs at least 2 colours and 2 objects (the named box and its twin)")

    torch.manual_seed(args.seed)
    held_out = draw(
        args.held_out,
        args.categories,
        args.objects,
        args.offset,
        torch.Generator().manual_seed(10_000 + args.seed),
        args.relation,
        args.colours,
    )
    options = fusion_options(args.coordinates, args.widths)
    model = Binder(
        args.fusion, args.categories, args.colours, text=args.text, relations=args.relation == "any", **options
    )
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.01)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, args.lr, total_steps=args.steps, pct_start=0.05)
    region_loss = RegionBCELoss(pos_weight=10.0)  # the probe's
    generator = torch.Generator().manual_seed(args.seed)
    scored_at = {max(1, round(args.steps * k / 3)) for k in (1, 2, 3)}
    history, start = [{"step": 0, **score(model, held_out, args.categories)}], time.time()
    for step in tqdm(range(1, args.steps + 1), desc="binding"):
        features, named, hue, said, region, _ = draw(
            args.batch, args.categories, args.objects, args.offset, generator, args.relation, args.colours
        )
        logits = model(features, named, hue, said)
        loss = region_loss(HeadOutput("heatmap", logits=logits), {"region_mask": region})
        if args.name_weight > 0:
            loss = loss + args.name_weight * model.naming_loss(named, hue, said)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        schedule.step()
        if step in scored_at:
            history.append({"step": step, "loss": round(loss.item(), 4), **score(model, held_out, args.categories)})
            tqdm.write(json.dumps(history[-1]))
    result = {"args": vars(args), "seconds": round(time.time() - start, 1), "history": history}
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

"""Is the named object's colour there to be matched — in the cells' keys, in the reference vector, or in neither?

A ``fusion=referent`` checkpoint finds the named object by a dot product of a reference vector (attention-pooled
from the instruction's token states) with every working cell's key (src/beacon/models/fusion/referent.py). Where a
same-category twin is in view, only the colour word tells the named piece from the twin. On the landmark samples
whose instruction names a colour ("the red sofa"), this script takes

- **bev**: F_BEV pooled to the working grid (what the cells are made of, before the coordinates are appended) at
  the working cell holding the named object's centre;
- **key**: the key vector (``fusion.keys``) at that cell;
- **reference**: the first reference vector (``fusion.reference``, slot 0);

and fits a linear classifier (multinomial logistic regression on standardised features) from each to the colour
word and to the category, on ``--train-samples`` training samples spread over the train split, scored on
``--samples`` val samples against the most common class's share. A colour the keys do not carry cannot be matched
whatever the words give; a colour the reference drops cannot be asked for::

    python experiments/foundation/colour_probe.py runs/<run>/stage2/checkpoints/last.ckpt --out FILE.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from referent_breakdown import spread
from rich.progress import track
from torch.utils.data import DataLoader

from beacon.data import open_split
from beacon.data.datamodule import collate
from beacon.lit.checkpoint import stage2_and_split
from beacon.sim.procedural.catalogue import first_reference

#: Steps of the full-batch classifier fit, and its L2 weight.
FIT_STEPS, WEIGHT_DECAY = 300, 1e-3


def named_cell(centres: torch.Tensor, xy: list[float]) -> int | None:
    """The working cell (row-major index into ``centres`` (S², 2) metres) nearest ``xy``; None when ``xy`` lies
    farther than a cell's diagonal from every centre (outside the grid)."""
    distance = torch.linalg.vector_norm(centres - torch.tensor(xy, dtype=centres.dtype), dim=-1)
    pitch = float(torch.linalg.vector_norm(centres[1] - centres[0]))
    best = int(distance.argmin())
    return best if float(distance[best]) <= pitch * 2**0.5 else None


@torch.no_grad()
def features(module, dataset, batch_size: int = 16) -> dict[str, object]:
    """Per colour-naming landmark sample of ``dataset``: pooled F_BEV (N, C) and the key (N, c) at the named object's
    cell, the first reference vector (N, c), its colour word and category."""
    model, fusion = module.model.eval(), module.model.head.fusion
    seen: dict[str, torch.Tensor] = {}
    coordinates = len(fusion.coords)
    hooks = [
        fusion.cells.register_forward_hook(
            lambda _m, inputs, _out: seen.__setitem__("bev", inputs[0][:, :-coordinates])
        ),
        fusion.keys.register_forward_hook(lambda _m, _i, out: seen.__setitem__("keys", out)),
        fusion.reference.register_forward_hook(lambda _m, _i, out: seen.__setitem__("reference", out)),
    ]
    bevs, keys, references, colours, categories = [], [], [], [], []
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=False, collate_fn=collate)
    centres = fusion.centres.cpu()
    try:
        for batch in track(loader, description=f"features of {len(dataset)} samples", transient=True):
            model(batch)
            cell_bev = seen["bev"].flatten(2).transpose(1, 2).float().cpu()  # (B, S², C)
            cell_keys = seen["keys"].flatten(2).transpose(1, 2).float().cpu()  # (B, S², c)
            reference = seen["reference"][:, 0].float().cpu()  # (B, c)
            for k, (text, referred) in enumerate(zip(batch["instruction"], batch["referred_xy"], strict=True)):
                if not referred:
                    continue
                category, colour = first_reference(text)
                cell = named_cell(centres, referred[0])
                if colour is None or cell is None:
                    continue
                bevs.append(cell_bev[k, cell])
                keys.append(cell_keys[k, cell])
                references.append(reference[k])
                colours.append(colour)
                categories.append(category)
    finally:
        for hook in hooks:
            hook.remove()
    if not colours:
        raise SystemExit(f"none of the {len(dataset)} samples is a landmark sample naming a colour in the grid")
    return {
        "bev": torch.stack(bevs),
        "key": torch.stack(keys),
        "reference": torch.stack(references),
        "colour": colours,
        "category": categories,
    }


def probe(train_x: torch.Tensor, train_y: list[str], val_x: torch.Tensor, val_y: list[str]) -> dict[str, float]:
    """A multinomial logistic regression fitted on (train_x (N, c), train_y), scored on the val pair: accuracy and
    the most common training class's share of val, in percent, and how many val samples carry a class the training
    samples never showed (scored wrong: the probe cannot name it)."""
    classes = sorted(set(train_y))
    index = {name: k for k, name in enumerate(classes)}
    mean, std = train_x.mean(0), train_x.std(0).clamp_min(1e-6)
    x, xv = (train_x - mean) / std, (val_x - mean) / std
    y = torch.tensor([index[name] for name in train_y])
    linear = torch.nn.Linear(x.shape[1], len(classes))
    optimiser = torch.optim.LBFGS(linear.parameters(), max_iter=FIT_STEPS, line_search_fn="strong_wolfe")

    def closure():
        optimiser.zero_grad()
        loss = torch.nn.functional.cross_entropy(linear(x), y) + WEIGHT_DECAY * linear.weight.square().sum()
        loss.backward()
        return loss

    optimiser.step(closure)
    with torch.no_grad():
        guess = [classes[k] for k in linear(xv).argmax(1).tolist()]
    common = max(classes, key=train_y.count)
    return {
        "count": len(val_y),
        "accuracy": 100.0 * float(np.mean([g == t for g, t in zip(guess, val_y, strict=True)])),
        "most_common": 100.0 * val_y.count(common) / len(val_y),
        "unseen_in_training": sum(name not in index for name in val_y),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--samples", type=int, default=1200, help="val samples, spread evenly over the split")
    parser.add_argument("--train-samples", type=int, default=2400, help="training samples to fit the probes on")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    module, val = stage2_and_split(args.checkpoint, args.data, "val")
    train = open_split(args.data, "train")
    fitted = features(module, spread(train, args.train_samples))
    scored = features(module, spread(val, args.samples))
    report: dict[str, object] = {"checkpoint": str(args.checkpoint), "train_count": len(fitted["colour"])}
    for source in ("bev", "key", "reference"):
        for label in ("colour", "category"):
            report[f"{label}_from_{source}"] = probe(fitted[source], fitted[label], scored[source], scored[label])
            print(f"{label} from {source}:", report[f"{label}_from_{source}"])
    if args.out:
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()

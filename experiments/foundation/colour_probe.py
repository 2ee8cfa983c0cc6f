"""Is the named object's colour there to be matched — in the cells' keys, in the reference vector, or in neither?

A ``fusion=referent`` checkpoint finds the named object by a dot product of a reference vector (attention-pooled
from the instruction's token states) with every working cell's key (src/beacon/models/fusion/referent.py). Where a
same-category twin is in view, only the colour word tells the named piece from the twin. On the landmark samples
whose instruction names a colour ("the red sofa"), this script takes

- **encoder**: the frozen image encoder's features (before the trained 1×1 projection), lifted to the BEV grid as
  the image branch lifts its own output (``lift_to_bev``) and pooled to the working grid as the fusion pools F_BEV,
  at the working cell holding the named object's centre — what the views give that cell (``image_branch=timm``
  only; with a feature cache the cached features);
- **image**: the image branch's output (projected and lifted, before the gate) pooled the same way, at that cell;
- **bev**: F_BEV pooled to the working grid (what the cells are made of, before the coordinates are appended) at
  that cell;
- **key**: the key vector (``fusion.keys``) at that cell;
- **reference**: the first reference vector (``fusion.reference``, slot 0);

and fits a linear classifier (multinomial logistic regression on standardised features) from each to the colour
word and to the category, on ``--train-samples`` training samples spread over the train split, scored on
``--samples`` val samples against the most common class's share — over them all, and over the samples whose views
show the named object (at least ``SEEN_PIXELS`` pixels of its category within ``--radius`` of its centre, as
referent_breakdown.py counts them): a colour no view shows is in no cell. It counts too how many of the samples
have any of the named object's lifted pixels in that working cell, and in the 3 × 3 working cells around it: the
views see an object's faces, which can land in the cells before its centre. A colour the keys do not carry cannot be
matched whatever the words give; a colour the reference drops cannot be asked for::

    python experiments/foundation/colour_probe.py runs/<run>/stage2/checkpoints/last.ckpt --out FILE.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import torch
from referent_breakdown import CHUNK, category_points, spread
from rich.progress import track
from torch.utils.data import DataLoader

from beacon.data import open_split
from beacon.data.datamodule import collate
from beacon.geometry import BEVGrid
from beacon.lit.checkpoint import stage2_and_split
from beacon.models.image_branch.lift import lift_to_bev
from beacon.models.observations import distinct_observations
from beacon.sim.procedural.catalogue import first_reference

#: Steps of the full-batch classifier fit, and its L2 weight.
FIT_STEPS, WEIGHT_DECAY = 300, 1e-3
#: Pixels of the named category near the object for it to count as seen (referent_breakdown.py's "seen" bin).
SEEN_PIXELS = 50


def named_cell(centres: torch.Tensor, xy: list[float]) -> int | None:
    """The working cell (row-major index into ``centres`` (S², 2) metres) nearest ``xy``; None when ``xy`` lies
    farther than a cell's diagonal from every centre (outside the grid)."""
    distance = torch.linalg.vector_norm(centres - torch.tensor(xy, dtype=centres.dtype), dim=-1)
    pitch = float(torch.linalg.vector_norm(centres[1] - centres[0]))
    best = int(distance.argmin())
    return best if float(distance[best]) <= pitch * 2**0.5 else None


def lifted_encoder_features(branch, seen: dict[str, torch.Tensor], z_range: tuple[float, float] | None = None):
    """Hooks on an ``image_branch=timm`` ``branch`` that put into ``seen["encoder"]`` its encoder's features (the
    projection's input) lifted to the BEV grid (B, encoder_channels, G, G) the way the branch lifts its output — or
    keeping the points whose heights lie in ``z_range`` instead of the branch's."""
    inputs: dict[str, tuple] = {}
    heights = branch.z_range if z_range is None else z_range

    def lift(_module, args, _out) -> None:
        depth, intrinsics, cam_to_agent = inputs["views"]
        seen["encoder"] = lift_to_bev(args[0], depth, intrinsics, cam_to_agent, branch.grid, heights)

    return [
        branch.register_forward_pre_hook(lambda _m, args: inputs.__setitem__("views", args[1:4])),
        branch.project.register_forward_hook(lift),
    ]


def object_pixels_at_cell(
    items: list[dict], centres: list, working: BEVGrid, z_range: tuple[float, float], radius_m: float
) -> tuple[list[int], list[int], list[int]]:
    """Per loaded sample, how many of its first named object's pixels (its category within ``radius_m`` of the
    centre ``centres[k]``, valid depth) the views show, and how many of those — kept by the lift's ``z_range`` —
    land in the ``working`` grid's cell holding that centre, and in the 3 × 3 cells around it."""
    points, near, shows = category_points(items, centres, radius_m)
    seen = near & shows
    kept = seen & (points[..., 2] >= z_range[0]) & (points[..., 2] <= z_range[1])
    cells = working.xy_to_cell(points[..., :2])  # (B, V, H, W, 2)
    centre = working.xy_to_cell(torch.tensor(centres, dtype=points.dtype))[:, None, None, None]  # (B, 1, 1, 1, 2)
    apart = (cells - centre).abs().amax(-1)  # cells apart in the larger of the two directions
    return tuple(mask.flatten(1).sum(1).tolist() for mask in (seen, kept & (apart == 0), kept & (apart <= 1)))


def named_object_pixels(
    dataset, rows: list[int], centres: list, working: BEVGrid, z_range: tuple[float, float], radius_m: float
) -> dict[str, np.ndarray]:
    """:func:`object_pixels_at_cell` over the samples ``rows`` of ``dataset`` and their named objects' ``centres``,
    loaded and unprojected ``CHUNK`` at a time: (len(rows),) arrays ``seen``, ``in_cell`` and ``around_cell``."""
    counts: list[list[int]] = [[], [], []]
    for start in range(0, len(rows), CHUNK):
        chunk = slice(start, start + CHUNK)
        items = [dataset[k] for k in rows[chunk]]
        parts = object_pixels_at_cell(items, centres[chunk], working, z_range, radius_m)
        for total, part in zip(counts, parts, strict=True):
            total += part
    return {name: np.asarray(values) for name, values in zip(("seen", "in_cell", "around_cell"), counts, strict=True)}


@torch.no_grad()
def features(module, dataset, encoder_z_min: float | None = None, batch_size: int = 16) -> dict[str, object]:
    """Per colour-naming landmark sample of ``dataset``: the lifted encoder features (N, E) and the image branch's
    output (N, I) at the named object's BEV cell, pooled F_BEV (N, C) and the key (N, c) at its working cell, the
    first reference vector (N, c), its colour word and category, the sample's row and the object's centre. With
    ``encoder_z_min`` the encoder tap keeps only the points from that height up (what a lift without the floor
    would give the cell)."""
    model, fusion = module.model.eval(), module.model.head.fusion
    branch = model.bev_encoder.image_branch
    if not hasattr(branch, "project"):
        raise SystemExit(f"the probe reads image_branch=timm features; this checkpoint's is {type(branch).__name__}")
    seen: dict[str, torch.Tensor] = {}
    coordinates = len(fusion.coords)
    hooks = [
        *lifted_encoder_features(branch, seen, None if encoder_z_min is None else (encoder_z_min, branch.z_range[1])),
        branch.register_forward_hook(lambda _m, _i, out: seen.__setitem__("image", out)),
        fusion.cells.register_forward_hook(
            lambda _m, inputs, _out: seen.__setitem__("bev", inputs[0][:, :-coordinates])
        ),
        fusion.keys.register_forward_hook(lambda _m, _i, out: seen.__setitem__("keys", out)),
        fusion.reference.register_forward_hook(lambda _m, _i, out: seen.__setitem__("reference", out)),
    ]
    taps: dict[str, list[torch.Tensor]] = {name: [] for name in ("encoder", "image", "bev", "key", "reference")}
    colours, categories, rows, centres_xy = [], [], [], []
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=False, collate_fn=collate)
    centres = fusion.centres.cpu()
    try:
        for start, batch in zip(
            itertools.count(0, batch_size),
            track(loader, description=f"features of {len(dataset)} samples", transient=True),
            strict=False,
        ):
            model(batch)
            shared = distinct_observations(batch)  # the BEV encoder ran once per distinct observation
            for tap in ("encoder", "image"):  # per sample, pooled to the working grid as the fusion pools F_BEV
                per_sample = seen[tap] if shared is None else seen[tap][shared[1]]
                seen[tap] = torch.nn.functional.adaptive_avg_pool2d(per_sample, fusion.work_size)
            per_cell = {
                name: seen[tap].flatten(2).transpose(1, 2).float().cpu()  # (B, S², channels)
                for name, tap in (("encoder", "encoder"), ("image", "image"), ("bev", "bev"), ("key", "keys"))
            }
            reference = seen["reference"][:, 0].float().cpu()  # (B, c)
            for k, (text, referred) in enumerate(zip(batch["instruction"], batch["referred_xy"], strict=True)):
                if not referred:
                    continue
                category, colour = first_reference(text)
                cell = named_cell(centres, referred[0])
                if colour is None or cell is None:
                    continue
                for name in ("encoder", "image", "bev", "key"):
                    taps[name].append(per_cell[name][k, cell])
                taps["reference"].append(reference[k])
                colours.append(colour)
                categories.append(category)
                rows.append(start + k)
                centres_xy.append(referred[0])
    finally:
        for hook in hooks:
            hook.remove()
    if not colours:
        raise SystemExit(f"none of the {len(dataset)} samples is a landmark sample naming a colour in the grid")
    return {
        **{name: torch.stack(values) for name, values in taps.items()},
        "colour": colours,
        "category": categories,
        "rows": rows,
        "centres": centres_xy,
    }


def probe(
    train_x: torch.Tensor, train_y: list[str], val_x: torch.Tensor, val_y: list[str], val_shown: np.ndarray
) -> dict[str, float]:
    """A multinomial logistic regression fitted on (train_x (N, c), train_y), scored on the val pair: accuracy and
    the most common training class's share of val, in percent, over all val samples and over those ``val_shown``
    (N,) bool marks, and how many val samples carry a class the training samples never showed (scored wrong: the
    probe cannot name it)."""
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
    right = np.asarray([g == t for g, t in zip(guess, val_y, strict=True)])
    return {
        "count": len(val_y),
        "accuracy": 100.0 * float(right.mean()),
        "most_common": 100.0 * val_y.count(common) / len(val_y),
        "shown_count": int(val_shown.sum()),
        "accuracy_shown": 100.0 * float(right[val_shown].mean()) if val_shown.any() else float("nan"),
        "unseen_in_training": sum(name not in index for name in val_y),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--samples", type=int, default=1200, help="val samples, spread evenly over the split")
    parser.add_argument("--train-samples", type=int, default=2400, help="training samples to fit the probes on")
    parser.add_argument("--radius", type=float, default=1.0, help="metres around the object that count as it seen")
    parser.add_argument(
        "--encoder-z-min", type=float, help="lift the encoder tap from this height (metres) up, not the branch's"
    )
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    module, val = stage2_and_split(args.checkpoint, args.data, "val")
    train = open_split(args.data, "train")
    fitted = features(module, spread(train, args.train_samples), args.encoder_z_min)
    scored_split = spread(val, args.samples)
    scored = features(module, scored_split, args.encoder_z_min)
    branch, fusion = module.model.bev_encoder.image_branch, module.model.head.fusion
    working = BEVGrid(branch.grid.extent_m, 2 * branch.grid.extent_m / fusion.work_size)
    pixels = named_object_pixels(scored_split, scored["rows"], scored["centres"], working, branch.z_range, args.radius)
    shown = pixels["seen"] >= SEEN_PIXELS
    report: dict[str, object] = {
        "checkpoint": str(args.checkpoint),
        "train_count": len(fitted["colour"]),
        "encoder_z_min": args.encoder_z_min,
        "object_in_cell": {
            "count": len(scored["colour"]),
            "shown": int(shown.sum()),
            "pixels_in_cell": int((pixels["in_cell"] > 0).sum()),
            "pixels_in_3x3": int((pixels["around_cell"] > 0).sum()),
        },
    }
    print("the named object's lifted pixels at its working cell:", report["object_in_cell"])
    for source in ("encoder", "image", "bev", "key", "reference"):
        for label in ("colour", "category"):
            report[f"{label}_from_{source}"] = probe(
                fitted[source], fitted[label], scored[source], scored[label], shown
            )
            print(f"{label} from {source}:", report[f"{label}_from_{source}"])
    if args.out:
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""Does a trained model's F_NAV say where an ego instruction goes? A linear probe on its [NAV] states.

An ego instruction ("turn left and move forward 2.5 meters") names one of 16 targets relative to the agent: four
relations × four distances. The decoder can place such a target from F_NAV alone (up to the snap to free space), so
if a linear map on F_NAV does not tell the 16 apart, the instruction states are what hold the ego family back; if it
does, the decoder is slow to use them. The probe: a multinomial logistic regression on the [NAV] states of the
train split's ego samples, scored on the val split's. Beside it, the ceiling of a predictor that reads the
instruction perfectly and ignores the scene: how often the unsnapped point (distance × direction) lies within
0.5 / 1.0 / 1.5 m of the stored target.

    python experiments/foundation/nav_probe.py RUN_DIR [RUN_DIR ...] --out experiments/foundation/runs/NAME/metrics.json
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import torch
from tqdm import tqdm

from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.lit.checkpoint import load_stage2

EGO_ANGLES = {"straight": 0.0, "turn left": math.pi / 2, "turn right": -math.pi / 2, "turn around": math.pi}
DISTANCES = (2.0, 2.5, 3.0, 3.5)
THRESHOLDS_M = (0.5, 1.0, 1.5)


def ego_samples(dataset, limit: int | None) -> list[int]:
    """Indices of the dataset's first ``limit`` ego samples (all without a limit)."""
    indices = []
    for index in range(len(dataset)):
        if limit and len(indices) == limit:
            break
        if dataset[index]["family"] == "ego":
            indices.append(index)
    return indices


def label_of(sample: dict) -> tuple[int, float, float]:
    """(class index among relation × distance, ideal x, ideal y in the agent frame) of an ego sample."""
    distance = float(re.search(r"(\d+(?:\.\d+)?) meters", sample["instruction"]).group(1))
    angle = EGO_ANGLES[sample["relation"]]
    index = list(EGO_ANGLES).index(sample["relation"]) * len(DISTANCES) + DISTANCES.index(distance)
    return index, distance * math.cos(angle), distance * math.sin(angle)


@torch.no_grad()
def nav_states(model, dataset, indices: list[int], batch_size: int = 32) -> torch.Tensor:
    """F_NAV (N, D) of the samples ``indices``."""
    states = []
    for start in tqdm(range(0, len(indices), batch_size), desc="F_NAV", leave=False, disable=None):
        batch = collate([dataset[i] for i in indices[start : start + batch_size]])
        states.append(model.vlm(batch).nav.float())
    return torch.cat(states)


def linear_probe(train_x, train_y, test_x, test_y, classes: int, steps: int = 500) -> dict[str, float]:
    """Accuracy (%) on the test set of a logistic regression fitted on standardised train features: of the 16
    targets, and of their relation and distance parts."""
    mean, std = train_x.mean(0), train_x.std(0) + 1e-6
    train_x, test_x = (train_x - mean) / std, (test_x - mean) / std
    layer = torch.nn.Linear(train_x.shape[1], classes)
    optimiser = torch.optim.LBFGS(layer.parameters(), max_iter=steps, line_search_fn="strong_wolfe")

    def closure():
        optimiser.zero_grad()
        loss = torch.nn.functional.cross_entropy(layer(train_x), train_y) + 1e-3 * layer.weight.square().sum()
        loss.backward()
        return loss

    optimiser.step(closure)
    with torch.no_grad():
        predicted = layer(test_x).argmax(1)

    def share(hit: torch.Tensor) -> float:
        return 100.0 * hit.float().mean().item()

    parts = len(DISTANCES)
    return {
        "target": share(predicted == test_y),
        "relation": share(predicted // parts == test_y // parts),
        "distance": share(predicted % parts == test_y % parts),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (each with stage2/checkpoints/last.ckpt)")
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--train-limit", type=int, default=1500)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.manual_seed(0)
    train, val = open_split(args.data, "train"), open_split(args.data, "val")
    train_indices = ego_samples(train, args.train_limit)
    val_indices = ego_samples(val, None)
    train_labels = torch.tensor([label_of(train[i])[0] for i in train_indices])
    val_info = [(label_of(val[i]), val[i]["target_xy"]) for i in val_indices]
    val_labels = torch.tensor([label for (label, _, _), _ in val_info])
    gaps = torch.tensor([math.dist((x, y), target) for (_, x, y), target in val_info])
    result = {
        "val_ego_samples": len(val_indices),
        "train_ego_samples": len(train_indices),
        "classes": len(EGO_ANGLES) * len(DISTANCES),
        "most_common_class": 100.0 * val_labels.bincount().max().item() / len(val_labels),
        "ideal_point_within_m": {f"{t:g}": 100.0 * (gaps <= t).float().mean().item() for t in THRESHOLDS_M},
        "runs": {},
    }
    for run in args.runs:
        model = load_stage2(run / "stage2" / "checkpoints" / "last.ckpt").model.eval()
        scores = linear_probe(
            nav_states(model, train, train_indices),
            train_labels,
            nav_states(model, val, val_indices),
            val_labels,
            result["classes"],
        )
        result["runs"][str(run)] = {"nav_linear_probe": scores}
        print(run, "F_NAV linear probe on the val ego samples (%):", {k: round(v, 1) for k, v in scores.items()})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))


if __name__ == "__main__":
    main()

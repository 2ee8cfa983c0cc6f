"""Does a trained model's F_NAV say where an ego instruction goes? A linear probe on its [NAV] states.

An ego instruction ("turn left and move forward 2.5 meters") names one of 16 targets relative to the agent: four
relations × four distances. The decoder can place such a target from F_NAV alone (up to the snap to free space), so
if a linear map on F_NAV does not tell the 16 apart, the instruction states are what hold the ego family back; if it
does, the decoder is slow to use them. The probe: a multinomial logistic regression on the [NAV] states of the
train split's ego samples, scored on the val split's, and the same probe on the mean of the final hidden states
over the instruction's tokens and [NAV], each LayerNormed (does the sequence say more than its [NAV] summary?).
Beside them, the ceiling of a predictor that reads the instruction perfectly and ignores the scene: how often the
unsnapped point (distance × direction) lies within 0.5 / 1.0 / 1.5 m of the stored target. For a model whose
fusion guesses the target (``model.fusion.nav_guess``), also how often the guess's most likely cell lies within
those radii of the target.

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
from beacon.metrics.located import located_xy
from beacon.models.fusion.token_mean import token_mean
from beacon.sim.procedural.instructions import EGO_DISTANCES_M, EGO_TURNS

THRESHOLDS_M = (0.5, 1.0, 1.5)


def family_samples(dataset, family: str, limit: int | None) -> list[dict]:
    """The dataset's first ``limit`` samples of one instruction family (all without a limit), each read once."""
    samples = []
    for index in range(len(dataset)):
        if limit and len(samples) == limit:
            break
        sample = dataset[index]
        if sample["family"] == family:
            samples.append(sample)
    return samples


def label_of(sample: dict) -> tuple[int, float, float]:
    """(class index among relation × distance, ideal x, ideal y in the agent frame) of an ego sample."""
    distance = float(re.search(r"(\d+(?:\.\d+)?) meters", sample["instruction"]).group(1))
    angle = EGO_TURNS[sample["relation"]]
    index = list(EGO_TURNS).index(sample["relation"]) * len(EGO_DISTANCES_M) + EGO_DISTANCES_M.index(distance)
    return index, distance * math.cos(angle), distance * math.sin(angle)


def batches_of(samples: list[dict], batch_size: int = 32) -> list[dict]:
    """The samples collated into batches, once, for every run's forward passes."""
    return [collate(samples[start : start + batch_size]) for start in range(0, len(samples), batch_size)]


@torch.no_grad()
def instruction_states(model, batches: list[dict]) -> tuple[torch.Tensor, torch.Tensor]:
    """F_NAV (N, D) and the mean of the LayerNormed final hidden states over the instruction tokens and [NAV]
    (N, D) — what ``guess_from=nav_and_tokens`` reads, up to the LayerNorm's per-feature scale and shift, which the
    probe's standardisation removes."""
    nav, pooled = [], []
    for batch in tqdm(batches, desc="instruction states", leave=False, disable=None):
        output = model.vlm(batch)
        hidden = output.hidden.float()
        nav.append(output.nav.float())
        pooled.append(token_mean(torch.nn.functional.layer_norm(hidden, hidden.shape[-1:]), output.hidden_mask.bool()))
    return torch.cat(nav), torch.cat(pooled)


@torch.no_grad()
def guess_within(model, batches: list[dict]) -> dict[str, float] | None:
    """Share (%) of the samples whose nav guess (its most likely cell) lies within each threshold of the target;
    None when the model's fusion makes no guess."""
    if getattr(getattr(model.head, "fusion", None), "guess", None) is None:
        return None
    gaps = []
    for batch in tqdm(batches, desc="guess", leave=False, disable=None):
        guessed = located_xy(model(batch).head.guess)[:, 0].float()
        gaps.append(torch.linalg.vector_norm(guessed - batch["target_xy"].float(), dim=-1))
    gap = torch.cat(gaps)
    return {f"{t:g}": 100.0 * (gap <= t).float().mean().item() for t in THRESHOLDS_M}


def fit_predict(train_x, train_y, test_x, classes: int, steps: int = 500) -> torch.Tensor:
    """(N_test,) the classes a logistic regression (L2 1e-3, L-BFGS) fitted on standardised train features
    (N_train, D) with labels (N_train,) predicts for the test features (N_test, D)."""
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
        return layer(test_x).argmax(1)


def linear_probe(train_x, train_y, test_x, test_y, classes: int, steps: int = 500) -> dict[str, float]:
    """Accuracy (%) on the test set of a logistic regression fitted on standardised train features: of the 16
    targets, and of their relation and distance parts."""
    predicted = fit_predict(train_x, train_y, test_x, classes, steps)

    def share(hit: torch.Tensor) -> float:
        return 100.0 * hit.float().mean().item()

    parts = len(EGO_DISTANCES_M)
    return {
        "target": share(predicted == test_y),
        "relation": share(predicted // parts == test_y // parts),
        "distance": share(predicted % parts == test_y % parts),
    }


def probe_command(description: str, family: str) -> tuple[argparse.Namespace, list[dict], list[dict]]:
    """A probe script's command line (run folders, ``--data``, ``--train-limit``, ``--out``) and its samples of
    ``family``: the train split's first ``--train-limit`` and the whole val split's; the seed set to 0."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (each with stage2/checkpoints/last.ckpt)")
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--train-limit", type=int, default=1500)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.manual_seed(0)
    train = family_samples(open_split(args.data, "train"), family, args.train_limit)
    return args, train, family_samples(open_split(args.data, "val"), family, None)


def main() -> None:
    args, train, val = probe_command(__doc__.splitlines()[0], "ego")
    train_labels = torch.tensor([label_of(sample)[0] for sample in train])
    val_info = [(label_of(sample), sample["target_xy"]) for sample in val]
    val_labels = torch.tensor([label for (label, _, _), _ in val_info])
    gaps = torch.tensor([math.dist((x, y), target) for (_, x, y), target in val_info])
    train_batches, val_batches = batches_of(train), batches_of(val)
    result = {
        "val_ego_samples": len(val),
        "train_ego_samples": len(train),
        "classes": len(EGO_TURNS) * len(EGO_DISTANCES_M),
        "most_common_class": 100.0 * val_labels.bincount().max().item() / len(val_labels),
        "ideal_point_within_m": {f"{t:g}": 100.0 * (gaps <= t).float().mean().item() for t in THRESHOLDS_M},
        "runs": {},
    }
    for run in args.runs:
        model = load_stage2(run / "stage2" / "checkpoints" / "last.ckpt").model.eval()
        (train_nav, train_pooled), (val_nav, val_pooled) = (
            instruction_states(model, train_batches),
            instruction_states(model, val_batches),
        )
        scores = linear_probe(train_nav, train_labels, val_nav, val_labels, result["classes"])
        pooled = linear_probe(train_pooled, train_labels, val_pooled, val_labels, result["classes"])
        result["runs"][str(run)] = {"nav_linear_probe": scores, "token_mean_linear_probe": pooled}
        print(run, "F_NAV linear probe on the val ego samples (%):", {k: round(v, 1) for k, v in scores.items()})
        print(run, "the same on the instruction tokens' mean state (%):", {k: round(v, 1) for k, v in pooled.items()})
        guess = guess_within(model, val_batches)
        if guess is not None:
            result["runs"][str(run)]["guess_within_m"] = guess
            print(run, "the nav guess within 0.5 / 1 / 1.5 m of the val ego targets (%):", guess)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))


if __name__ == "__main__":
    main()

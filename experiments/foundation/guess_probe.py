"""Where does a trained model's nav guess put the target, family by family? A probe on the val split.

A fusion with ``model.fusion.nav_guess`` reads a distribution over the cells of where the target is off the [NAV]
state alone (``loss.guess_weight`` supervises it with every sample's target). For each family of the val split this
prints how often the guess's most likely cell, and beside it the model's own prediction (the argmax of its
heatmap), lies within 0.5 / 1 / 1.5 m (Euclidean) of the target. A guess that is as good as the model on the
landmark family means [NAV] itself says where a named object's target is; a guess near a prior (the same cells for
every scene) means the decoder grounds it, if anything does.

    python experiments/foundation/guess_probe.py RUN_DIR [RUN_DIR ...] --out runs/NAME/metrics.json
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import torch
from tqdm import tqdm

from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.lit.checkpoint import load_stage2
from beacon.metrics.located import located_xy

THRESHOLDS_M = (0.5, 1.0, 1.5)


def shares(gaps: list[float]) -> dict[str, float]:
    """Percentage of ``gaps`` (metres) within each threshold."""
    gap = torch.tensor(gaps)
    return {f"{t:g}": 100.0 * (gap <= t).float().mean().item() for t in THRESHOLDS_M}


@torch.no_grad()
def probe(model, dataset, batch_size: int = 32) -> dict[str, dict]:
    """family -> {"samples", "guess_within_m", "prediction_within_m"} over ``dataset``, and "all" over every sample."""
    if getattr(getattr(model.head, "fusion", None), "guess", None) is None:
        raise SystemExit("this model's fusion makes no guess of the target (model.fusion.nav_guess is off)")
    guess_gaps, prediction_gaps = defaultdict(list), defaultdict(list)
    for start in tqdm(range(0, len(dataset), batch_size), desc="val", leave=False, disable=None):
        samples = [dataset[k] for k in range(start, min(start + batch_size, len(dataset)))]
        batch = collate(samples)
        output = model(batch)
        target = batch["target_xy"].float()
        guessed = torch.linalg.vector_norm(located_xy(output.head.guess)[:, 0].float() - target, dim=-1)
        predicted = torch.linalg.vector_norm(model.predict_xy(output).float() - target, dim=-1)
        for sample, g, p in zip(samples, guessed.tolist(), predicted.tolist(), strict=True):
            for family in (sample["family"], "all"):
                guess_gaps[family].append(g)
                prediction_gaps[family].append(p)
    return {
        family: {
            "samples": len(guess_gaps[family]),
            "guess_within_m": shares(guess_gaps[family]),
            "prediction_within_m": shares(prediction_gaps[family]),
        }
        for family in sorted(guess_gaps)
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (each with stage2/checkpoints/last.ckpt)")
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    dataset = open_split(args.data, "val")
    result = {}
    for run in args.runs:
        model = load_stage2(run / "stage2" / "checkpoints" / "last.ckpt").model.eval()
        result[str(run)] = probe(model, dataset)
        for family, row in result[str(run)].items():
            guess = {k: round(v, 1) for k, v in row["guess_within_m"].items()}
            prediction = {k: round(v, 1) for k, v in row["prediction_within_m"].items()}
            print(f"{run} {family} ({row['samples']}): guess {guess}, prediction {prediction}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Does a trained model's F_NAV say which object a landmark instruction names? A linear probe on its [NAV] states.

The paper's decoder reads the instruction through F_NAV alone, so F_NAV must carry the named object's category and
colour for the decoder to find it. The probe: a multinomial logistic regression on the [NAV] states of the train
split's landmark samples, fitted to the category the instruction names first and, separately, to the colour word
before it or none (the classes of ``fusion.name_referent``), scored on the val split's landmark samples; beside it
the same on the mean of the LayerNormed final hidden states over the instruction's tokens and [NAV] (does the
sequence say more than its [NAV] summary?) and the most common class of each label on val::

    python experiments/foundation/referent_probe.py RUN_DIR [RUN_DIR ...] --out experiments/foundation/runs/NAME.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

from beacon.lit.checkpoint import load_stage2
from beacon.models.fusion.referent_namer import CATEGORY_CLASSES, COLOUR_CLASSES, reference_classes

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the ego probe beside this script
from nav_probe import batches_of, fit_predict, instruction_states, probe_command


def accuracy(train_x, train_y, test_x, test_y, classes: int) -> float:
    """% of the test labels a linear probe fitted on the train features predicts."""
    return 100.0 * (fit_predict(train_x, train_y, test_x, classes) == test_y).float().mean().item()


def most_common(labels: torch.Tensor) -> float:
    """% of the labels in their most common class."""
    return 100.0 * labels.bincount().max().item() / len(labels)


def main() -> None:
    args, train, val = probe_command(__doc__.splitlines()[0], "landmark")
    train_labels = torch.tensor([reference_classes(sample["instruction"]) for sample in train])
    val_labels = torch.tensor([reference_classes(sample["instruction"]) for sample in val])
    labels = {"category": (0, len(CATEGORY_CLASSES)), "colour": (1, len(COLOUR_CLASSES))}
    result = {
        "val_landmark_samples": len(val),
        "train_landmark_samples": len(train),
        "most_common": {name: most_common(val_labels[:, column]) for name, (column, _) in labels.items()},
        "runs": {},
    }
    train_batches, val_batches = batches_of(train), batches_of(val)
    for run in args.runs:
        model = load_stage2(run / "stage2" / "checkpoints" / "last.ckpt").model.eval()
        train_states, val_states = instruction_states(model, train_batches), instruction_states(model, val_batches)
        scores = {}
        for reader, (train_x, val_x) in {
            "nav": (train_states[0], val_states[0]),
            "token_mean": (train_states[1], val_states[1]),
        }.items():
            scores[reader] = {
                name: accuracy(train_x, train_labels[:, column], val_x, val_labels[:, column], classes)
                for name, (column, classes) in labels.items()
            }
        result["runs"][str(run)] = scores
        print(run, json.dumps({k: {n: round(v, 1) for n, v in s.items()} for k, s in scores.items()}))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))


if __name__ == "__main__":
    main()

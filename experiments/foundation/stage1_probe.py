"""Does Stage 1 teach the VLM where the target is? Its choice of templated answer, family by family, on val.

Stage 1 instruction-tunes the VLM (with E3D's 3D positions on its image tokens) to answer every instruction with
the target's direction, one of eight 45° bins, and a small or big step (:mod:`beacon.data.stage1`). Here the
Stage-1 VLM of a run scores each of the 16 possible answers (in the run's ``optim.stage1.answer_form``) by its
log-likelihood after the prompt; its choice is the most likely one. Printed per family: how often the chosen
direction (and the whole answer) is the sample's, against two choices that ignore the scene, on the same split:
the family's most common direction, and each relation's ("behind", "turn left", …) — what the words alone can
give. For a landmark instruction the direction is fixed by where the named object stands, so a VLM whose choice
is far above those levels locates the object; one at them does not, and neither can a [NAV] state trained from it.

With ``--nav-train N`` the same run's [NAV] state (F_NAV, the final hidden state Stage 2 reads) is probed too: a
logistic regression from it to the direction bin, fitted on the first N train samples and scored per family on
val (``nav_direction``) — whether what the answers show is in the state the decoder is given.

    python experiments/foundation/stage1_probe.py RUN_DIR [RUN_DIR ...] --out runs/NAME/metrics.json
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import torch
from tqdm import tqdm

from beacon.data.datamodule import collate
from beacon.data.stage1 import DIRECTIONS, FORMS, in_form, parts
from beacon.data.store import open_split
from beacon.lit.checkpoint import load_stage
from beacon.models.vlm.ego_aligned import IGNORE_INDEX

ANSWERS = [FORMS["paper"].format(direction=d, step=s) for d in DIRECTIONS for s in ("small", "big")]


def direction_of(answer: str) -> str:
    """The direction bin an answer in the paper's template names."""
    return parts(answer)[0]


@torch.no_grad()
def answer_scores(vlm, samples: list[dict], form: str = "paper") -> torch.Tensor:
    """(len(samples), 16) summed log-likelihood of each of :data:`ANSWERS`, written in ``form`` (its tokens and the
    end of sequence), after each sample's prompt."""
    batch = collate([s for s in samples for _ in ANSWERS])
    output = vlm(batch, answers=[in_form(a, form) for a in ANSWERS] * len(samples))
    logp = torch.log_softmax(output.logits[:, :-1].float(), dim=-1)
    labels = output.labels[:, 1:]
    mask = labels != IGNORE_INDEX
    token = logp.gather(-1, labels.clamp_min(0)[..., None])[..., 0]
    return (token * mask).sum(1).view(len(samples), len(ANSWERS))


def probe(vlm, dataset, samples_per_batch: int = 4, form: str = "paper") -> dict[str, dict]:
    """family -> {"samples", "direction", "answer", "most_common_direction", "most_common_direction_by_relation"}
    (percentages) over ``dataset``."""
    chosen, truth, relation = defaultdict(list), defaultdict(list), defaultdict(list)
    for start in tqdm(range(0, len(dataset), samples_per_batch), desc="val", leave=False, disable=None):
        samples = [dataset[k] for k in range(start, min(start + samples_per_batch, len(dataset)))]
        best = answer_scores(vlm, samples, form).argmax(1).tolist()
        for sample, k in zip(samples, best, strict=True):
            if sample["stage1_answer"] not in ANSWERS:
                raise ValueError(f"{sample['sample_id']}: answer {sample['stage1_answer']!r} is not a templated one")
            for family in (sample["family"], "all"):
                chosen[family].append(ANSWERS[k])
                truth[family].append(sample["stage1_answer"])
                relation[family].append(sample["relation"])
    result = {}
    for family in sorted(truth):
        pairs = list(zip(chosen[family], truth[family], strict=True))
        directions = Counter(direction_of(t) for t in truth[family])
        by_relation = defaultdict(Counter)
        for r, t in zip(relation[family], truth[family], strict=True):
            by_relation[r][direction_of(t)] += 1
        result[family] = {
            "samples": len(pairs),
            "direction": 100.0 * sum(direction_of(c) == direction_of(t) for c, t in pairs) / len(pairs),
            "answer": 100.0 * sum(c == t for c, t in pairs) / len(pairs),
            "most_common_direction": 100.0 * directions.most_common(1)[0][1] / len(pairs),
            "most_common_direction_by_relation": 100.0
            * sum(c.most_common(1)[0][1] for c in by_relation.values())
            / len(pairs),
        }
    return result


@torch.no_grad()
def nav_states(vlm, dataset, indices: range, batch_size: int = 32) -> tuple[torch.Tensor, list[dict]]:
    """F_NAV (N, D) of ``dataset``'s samples at ``indices``, and each sample's direction and family."""
    states, labels = [], []
    for start in tqdm(range(0, len(indices), batch_size), desc="[NAV]", leave=False, disable=None):
        samples = [dataset[k] for k in indices[start : start + batch_size]]
        states.append(vlm(collate(samples)).nav.float())
        labels += [{"direction": direction_of(s["stage1_answer"]), "family": s["family"]} for s in samples]
    return torch.cat(states), labels


def direction_probe(
    train: tuple[torch.Tensor, list[dict]], test: tuple[torch.Tensor, list[dict]], steps: int = 500
) -> dict[str, float]:
    """family -> accuracy (%) on ``test`` of a logistic regression from standardised F_NAV to the direction bin,
    fitted (Adam, full batch) on ``train``; "all" over every test sample."""
    index = {d: k for k, d in enumerate(DIRECTIONS)}
    x_train, x_test = train[0], test[0]
    mean, std = x_train.mean(0), x_train.std(0) + 1e-6
    x_train, x_test = (x_train - mean) / std, (x_test - mean) / std
    y_train = torch.tensor([index[r["direction"]] for r in train[1]])
    y_test = torch.tensor([index[r["direction"]] for r in test[1]])
    generator = torch.Generator().manual_seed(0)
    probe = torch.nn.Linear(x_train.shape[1], len(DIRECTIONS))
    torch.nn.init.normal_(probe.weight, std=0.01, generator=generator)
    torch.nn.init.zeros_(probe.bias)
    optimizer = torch.optim.Adam(probe.parameters(), lr=0.01)
    for _ in range(steps):
        optimizer.zero_grad()
        torch.nn.functional.cross_entropy(probe(x_train), y_train).backward()
        optimizer.step()
    with torch.no_grad():
        right = (probe(x_test).argmax(1) == y_test).tolist()
    families = [r["family"] for r in test[1]]
    out = {
        f: 100.0 * sum(h for h, g in zip(right, families, strict=True) if g == f) / families.count(f)
        for f in sorted(set(families))
    }
    out["all"] = 100.0 * sum(right) / len(right)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (each with stage1/checkpoints/last.ckpt)")
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--nav-train", type=int, default=0, help="train samples for the F_NAV probe (0: none)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    dataset = open_split(args.data, "val")
    result = {}
    for run in args.runs:
        stage1 = load_stage(run / "stage1" / "checkpoints" / "last.ckpt")
        vlm = stage1.vlm.eval()
        result[str(run)] = probe(vlm, dataset, form=stage1.answer_form)
        if args.nav_train:
            train = nav_states(vlm, open_split(args.data, "train"), range(args.nav_train))
            nav = direction_probe(train, nav_states(vlm, dataset, range(len(dataset))))
            for family, accuracy in nav.items():
                result[str(run)][family]["nav_direction"] = accuracy
        for family, row in result[str(run)].items():
            print(
                f"{run} {family} ({row['samples']}): "
                + ", ".join(f"{k} {v:.1f}" for k, v in row.items() if k != "samples")
            )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()

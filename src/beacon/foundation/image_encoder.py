"""Pretraining the tiny image encoder on dense labels, and the linear probe that measures what it learnt.

The objective: per feature pixel (the encoder's stride-s map; its label is the label of the pixel at the centre of
its s × s block), cross-entropy of a category head and of a colour head (:mod:`beacon.foundation.labels`), both
1×1 convolutions on the encoder's features, so pretraining asks for features from which a linear map reads what
and which colour every pixel shows. The category term may weigh each class by a power of its rarity
(:func:`class_balance_weights`), so that the furniture categories are not drowned by walls and floor. The probe
fits fresh linear maps on frozen features of one set and scores them, per pixel, on another (the benchmark's val
scenes).
"""

from __future__ import annotations

from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.utils.data import DataLoader, Dataset

from beacon.foundation.curve import Curve
from beacon.foundation.labels import CATEGORY_LABELS, COLOUR_LABELS, IGNORE, STRUCTURE
from beacon.foundation.render_set import RenderedSet
from beacon.lit.schedule import warmup_cosine
from beacon.models.image_branch.timm import DenseTimmEncoder

TASKS = {"category": len(CATEGORY_LABELS), "colour": len(COLOUR_LABELS)}


def block_labels(labels: torch.Tensor, stride: int) -> torch.Tensor:
    """(N, H, W) pixel labels -> (N, H / stride, W / stride): the label of each block's centre pixel."""
    return labels[..., stride // 2 :: stride, stride // 2 :: stride]


def class_balance_weights(labels: torch.Tensor, classes: int, power: float) -> torch.Tensor:
    """(classes,) cross-entropy weights (share of class c)^(−power) over the labelled entries of ``labels``, scaled
    so that their mean over those entries is 1; 0 for a class that never occurs. ``power`` 0: all ones (plain
    cross-entropy on the present classes); 1: every present class weighs as much in total as any other."""
    if power < 0:
        raise ValueError(f"the class-balance power must be >= 0, got {power}")
    counts = torch.bincount(labels[labels != IGNORE].long().flatten(), minlength=classes).double()
    share = counts / counts.sum().clamp_min(1)
    weights = torch.where(counts > 0, share.clamp_min(1e-12) ** -power, torch.zeros_like(share))
    return (weights / (weights * share).sum()).float()


class DenseImages(Dataset):
    """The views of a :class:`RenderedSet` as single images: ``rgb`` uint8 (3, H, W), ``category``, ``colour``
    int64 (H, W); ``flip`` mirrors half of them left-right (by index parity, so the set stays deterministic)."""

    def __init__(self, rendered: RenderedSet, flip: bool = False) -> None:
        self.rgb, self.category, self.colour = rendered.images()
        self.flip = flip

    def __len__(self) -> int:
        return len(self.rgb)

    def category_weights(self, stride: int, power: float) -> torch.Tensor:
        """:func:`class_balance_weights` of the category labels of this set's stride-``stride`` feature pixels."""
        labels = block_labels(torch.as_tensor(self.category), stride)
        return class_balance_weights(labels, TASKS["category"], power)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        item = {"rgb": self.rgb[index], "category": self.category[index], "colour": self.colour[index]}
        if self.flip and index % 2:
            item = {key: value.flip(-1) for key, value in item.items()}
        return item


class ImageEncoderPretraining(L.LightningModule):
    """The encoder with a category head and a colour head; ``loss`` is the sum of their cross-entropies, the
    category one weighted per class by ``category_weights`` (len(CATEGORY_LABELS),) when given."""

    def __init__(
        self, encoder: dict[str, Any], optim: dict[str, Any], category_weights: torch.Tensor | None = None
    ) -> None:
        super().__init__()
        self.save_hyperparameters(ignore=["category_weights"])
        self.encoder = DenseTimmEncoder(encoder["model_name"], tuple(encoder["out_indices"]), encoder["channels"])
        self.heads = nn.ModuleDict({task: nn.Conv2d(self.encoder.channels, n, 1) for task, n in TASKS.items()})
        self.optim = optim
        if category_weights is not None and category_weights.shape != (TASKS["category"],):
            raise ValueError(f"category_weights must have shape ({TASKS['category']},), got {category_weights.shape}")
        self.register_buffer("category_weights", category_weights, persistent=False)

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Per task, the cross-entropy (mean over labelled feature pixels) and the accuracy on them."""
        features = self.encoder(batch["rgb"].float() / 255)
        out = {}
        for task, head in self.heads.items():
            target = block_labels(batch[task], self.encoder.stride)
            logits = head(features)
            weight = self.category_weights if task == "category" else None
            out[f"{task}_loss"] = F.cross_entropy(logits, target, weight=weight, ignore_index=IGNORE)
            labelled = target != IGNORE
            out[f"{task}_acc"] = (logits.argmax(1) == target)[labelled].float().mean()
        return out

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> torch.Tensor:
        parts = self.losses(batch)
        loss = sum(parts[f"{task}_loss"] for task in TASKS)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"pretraining loss is {float(loss)} at step {self.global_step}")
        self.log("pretrain/loss", loss, prog_bar=True)
        for name, value in parts.items():
            self.log(f"pretrain/{name}", value)
        return loss

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(self.parameters(), lr=self.optim["lr"], weight_decay=self.optim["weight_decay"])
        schedule = warmup_cosine(optimizer, int(self.optim["warmup_steps"]), int(self.optim["max_steps"]))
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}


@torch.no_grad()
def features_and_labels(
    encoder: DenseTimmEncoder, dataset: DenseImages, batch_size: int = 64
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Frozen features of every labelled feature pixel of ``dataset`` (P, C) and their labels per task (P,)."""
    encoder.eval()
    features, labels = [], {task: [] for task in TASKS}
    for batch in DataLoader(dataset, batch_size=batch_size):
        feature_map = encoder(batch["rgb"].float() / 255).permute(0, 2, 3, 1).flatten(0, 2)  # (B·h·w, C)
        targets = {task: block_labels(batch[task], encoder.stride).flatten() for task in TASKS}
        keep = targets["category"] != IGNORE
        features.append(feature_map[keep])
        for task in TASKS:
            labels[task].append(targets[task][keep])
    return torch.cat(features), {task: torch.cat(value) for task, value in labels.items()}


def linear_probe(
    train: tuple[torch.Tensor, dict[str, torch.Tensor]],
    test: tuple[torch.Tensor, dict[str, torch.Tensor]],
    steps: int = 300,
    max_train_pixels: int = 200_000,
    seed: int = 0,
) -> dict[str, Any]:
    """Fit one linear classifier per task on ``train`` features (at most ``max_train_pixels`` of them, drawn at
    random; standardised by their statistics; Adam, full batch) and score it on every ``test`` pixel: per-pixel
    accuracy, the mean of the per-class accuracies, and the accuracy on furniture pixels alone (where a colour
    name applies, and the category is one of the catalogue's), all in percent."""
    generator = torch.Generator().manual_seed(seed)
    keep = torch.randperm(len(train[0]), generator=generator)[:max_train_pixels]
    train = (train[0][keep], {task: labels[keep] for task, labels in train[1].items()})
    x_train, x_test = train[0].float(), test[0].float()
    mean, std = x_train.mean(0), x_train.std(0).clamp_min(1e-6)
    x_train, x_test = (x_train - mean) / std, (x_test - mean) / std
    result: dict[str, Any] = {"train_pixels": len(x_train), "test_pixels": len(x_test)}
    furniture = (test[1]["category"] >= len(STRUCTURE)).numpy()
    for task, classes in TASKS.items():
        y_train, y_test = train[1][task], test[1][task]
        probe = nn.Linear(x_train.shape[1], classes)
        nn.init.normal_(probe.weight, std=0.01, generator=generator)
        nn.init.zeros_(probe.bias)
        optimizer = torch.optim.Adam(probe.parameters(), lr=0.05)
        for _ in range(steps):
            optimizer.zero_grad()
            F.cross_entropy(probe(x_train), y_train).backward()
            optimizer.step()
        with torch.no_grad():
            predicted = probe(x_test).argmax(1)
        correct = (predicted == y_test).numpy()
        present = [c for c in range(classes) if (y_test == c).any()]
        block = {
            "accuracy": 100.0 * float(correct.mean()),
            "mean_class_accuracy": 100.0 * float(np.mean([correct[(y_test == c).numpy()].mean() for c in present])),
        }
        block["furniture_accuracy"] = 100.0 * float(correct[furniture].mean()) if furniture.any() else float("nan")
        result[task] = block
    return result


class LearningCurve(Curve):
    """The heads' per-pixel accuracy on ``dataset`` (the probe's test set) along training: ``points``
    [{step, category_acc, colour_acc}]."""

    def __init__(self, dataset: DenseImages, every_n_steps: int, batch_size: int = 64) -> None:
        super().__init__(every_n_steps)
        self.dataset, self.batch_size = dataset, batch_size

    @torch.no_grad()
    def measure(self, module: ImageEncoderPretraining) -> dict[str, float]:
        correct, total = dict.fromkeys(TASKS, 0), 0
        for batch in DataLoader(self.dataset, batch_size=self.batch_size):
            features = module.encoder(batch["rgb"].float() / 255)
            targets = {t: block_labels(batch[t], module.encoder.stride) for t in TASKS}
            labelled = targets["category"] != IGNORE
            total += int(labelled.sum())
            for task, head in module.heads.items():
                correct[task] += int(((head(features).argmax(1) == targets[task]) & labelled).sum())
        return {f"{t}_acc": 100.0 * correct[t] / max(total, 1) for t in TASKS}

"""A bounded cache of a frozen network's output per image, keyed by the image's bytes.

A frozen pretrained network in eval mode gives an image the same features every time, and training sees every
observation's views several times (Stage 2 of the best recipe: about three times each in 2 400 steps). The cache keeps
the outputs of the most recently used images up to ``budget_mb``; a batch runs the network on the images it has not
seen only. Each image is its own row of the network's batch, so that is exact when the network treats images
independently — true of a network in eval mode (batch norm on its running statistics).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable

import torch


class FeatureCache:
    """``cache(forward, images)`` = ``forward(images)`` for images (N, …) on the CPU, computed only for the images
    not cached; ``hits`` and ``misses`` count images. ``clear()`` forgets everything (new weights, another device)."""

    def __init__(self, budget_mb: float) -> None:
        if budget_mb <= 0:
            raise ValueError(f"a feature cache needs a positive budget, got {budget_mb} MB")
        self.budget_bytes = int(budget_mb * 2**20)
        self._rows: OrderedDict[bytes, torch.Tensor] = OrderedDict()
        self.bytes = 0
        self.hits = 0
        self.misses = 0

    def clear(self) -> None:
        self._rows.clear()
        self.bytes = 0

    def __len__(self) -> int:
        return len(self._rows)

    @staticmethod
    def _key(image: torch.Tensor) -> bytes:
        """The image's dtype, shape, bytes and whether CPU autocast is on (which changes the output's dtype)."""
        digest = hashlib.blake2b(image.contiguous().numpy().tobytes(), digest_size=16)
        digest.update(f"{image.dtype}{tuple(image.shape)}{torch.is_autocast_enabled('cpu')}".encode())
        return digest.digest()

    def _store(self, key: bytes, row: torch.Tensor) -> None:
        size = row.numel() * row.element_size()
        if size > self.budget_bytes:
            return
        self._rows[key] = row
        self.bytes += size
        while self.bytes > self.budget_bytes:
            _, evicted = self._rows.popitem(last=False)
            self.bytes -= evicted.numel() * evicted.element_size()

    def __call__(self, forward: Callable[[torch.Tensor], torch.Tensor], images: torch.Tensor) -> torch.Tensor:
        if images.device.type != "cpu":
            raise ValueError(f"the feature cache hashes images on the CPU; these are on {images.device}")
        keys = [self._key(image) for image in images]
        new: dict[bytes, int] = {}
        for position, key in enumerate(keys):
            if key not in self._rows:
                new.setdefault(key, position)
        computed: dict[bytes, torch.Tensor] = {}
        if new:
            outputs = forward(images[list(new.values())])
            computed = {key: row.clone() for key, row in zip(new, outputs, strict=True)}  # own storage per row
        self.misses += len(new)
        self.hits += len(keys) - len(new)
        rows = []
        for key in keys:
            if key in computed:
                rows.append(computed[key])
            else:
                self._rows.move_to_end(key)
                rows.append(self._rows[key])
        for key, row in computed.items():
            self._store(key, row)
        return torch.stack(rows)

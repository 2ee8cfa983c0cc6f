"""The training sampler: a shuffle that a checkpoint can resume part-way through an epoch.

Epoch ``e`` visits the permutation drawn from ``(seed, e)`` — the same on every run and independent of any other
random state — split across DDP ranks (rank ``r`` of ``w`` takes positions ``r, r + w, …`` of the permutation,
padded by wrapping so every rank has the same count). ``resume(epoch, position)`` makes the next iteration start
at ``position`` of this rank's share of ``epoch``: a run killed after k batches continues with batch k + 1 exactly
as the uninterrupted run would have (``beacon.lit.resume.TrainingPosition`` stores the position in checkpoints).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler

from beacon.distributed import rank_and_world


class ResumableShuffle(Sampler[int]):
    """Indices into a dataset of ``size`` samples; ``len`` is this rank's share of a whole epoch."""

    def __init__(self, size: int, seed: int = 0) -> None:
        if size < 1:
            raise ValueError(f"cannot sample from an empty dataset (size {size})")
        self.size, self.seed = size, seed
        self.epoch, self._start = 0, 0

    def set_epoch(self, epoch: int) -> None:
        """Called by Lightning at the start of every epoch."""
        if epoch != self.epoch:
            self.epoch, self._start = epoch, 0

    def resume(self, epoch: int, position: int) -> None:
        """Start the next iteration at ``position`` (samples already seen by this rank) of ``epoch``."""
        if not 0 <= position <= len(self):
            raise ValueError(f"resume position {position} outside this rank's epoch of {len(self)} samples")
        self.epoch, self._start = epoch, position

    def order(self, epoch: int) -> np.ndarray:
        """This rank's indices of ``epoch``, from the start."""
        rank, world = rank_and_world()
        permutation = np.random.default_rng([self.seed, epoch]).permutation(self.size)
        padded = np.resize(permutation, math.ceil(self.size / world) * world)
        return padded[rank::world]

    def __len__(self) -> int:
        return math.ceil(self.size / rank_and_world()[1])

    def __iter__(self) -> Iterator[int]:
        start, self._start = self._start, 0
        return iter(self.order(self.epoch)[start:].tolist())

"""The training sampler: a shuffle that a checkpoint can resume part-way through an epoch.

Epoch ``e`` visits the permutation drawn from ``(seed, e)`` — the same on every run and independent of any other
random state — split across DDP ranks (rank ``r`` of ``w`` takes positions ``r, r + w, …`` of the permutation,
padded by wrapping so every rank has the same count). ``resume(epoch, position)`` makes the next iteration start
at ``position`` of this rank's share of ``epoch``: a run killed after k batches continues with batch k + 1 exactly
as the uninterrupted run would have (``beacon.lit.resume.TrainingPosition`` stores the position in checkpoints).

With ``observation_group`` k > 1 (and the split's ``observation_starts``), the permutation keeps up to k
instructions of one observation next to each other: each observation's samples are shuffled and cut into runs
of k (its last run shorter), and the runs are shuffled. A batch of B then holds about B / k observations, whose
views the model encodes once (``beacon.models.observations``); every sample is still visited once an epoch. The
ranks of a grouped order take contiguous shares, so that runs stay whole.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler

from beacon.distributed import rank_and_world


class ResumableShuffle(Sampler[int]):
    """Indices into a dataset of ``size`` samples; ``len`` is this rank's share of a whole epoch."""

    def __init__(
        self, size: int, seed: int = 0, observation_group: int = 1, observation_starts: list[int] | None = None
    ) -> None:
        if size < 1:
            raise ValueError(f"cannot sample from an empty dataset (size {size})")
        if observation_group < 1:
            raise ValueError(f"observation_group must be >= 1, got {observation_group}")
        if observation_group > 1 and (
            observation_starts is None or observation_starts[0] != 0 or observation_starts[-1] != size
        ):
            raise ValueError(
                "observation_group > 1 needs the split's observation_starts (0, …, size): the first sample of each "
                "observation and the end"
            )
        self.size, self.seed = size, seed
        self.observation_group = observation_group
        self.observation_starts = observation_starts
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
        generator = np.random.default_rng([self.seed, epoch])
        share = math.ceil(self.size / world)
        if self.observation_group == 1:
            return np.resize(generator.permutation(self.size), share * world)[rank::world]
        runs = []
        for start, end in itertools.pairwise(self.observation_starts):
            samples = start + generator.permutation(end - start)
            runs += [samples[k : k + self.observation_group] for k in range(0, len(samples), self.observation_group)]
        order = np.concatenate([runs[k] for k in generator.permutation(len(runs))])
        return np.resize(order, share * world)[rank * share : (rank + 1) * share]

    def __len__(self) -> int:
        return math.ceil(self.size / rank_and_world()[1])

    def __iter__(self) -> Iterator[int]:
        start, self._start = self._start, 0
        return iter(self.order(self.epoch)[start:].tolist())

"""ResumableShuffle: a permutation per (seed, epoch), sharded across ranks, resumable part-way."""

from __future__ import annotations

from unittest import mock

import pytest

from beacon.data.sampler import ResumableShuffle


def test_each_epoch_is_a_permutation_fixed_by_seed_and_epoch() -> None:
    sampler = ResumableShuffle(10, seed=3)
    first = list(sampler)
    assert sorted(first) == list(range(10)) and list(ResumableShuffle(10, seed=3)) == first
    sampler.set_epoch(1)
    second = list(sampler)
    assert sorted(second) == list(range(10)) and second != first
    assert list(ResumableShuffle(10, seed=4)) != first


def test_ranks_split_an_epoch_evenly_and_cover_it() -> None:
    shares = []
    for rank in range(3):
        with mock.patch("beacon.data.sampler.rank_and_world", return_value=(rank, 3)):
            sampler = ResumableShuffle(10, seed=0)
            assert len(sampler) == 4
            shares.append(list(sampler))
    everything = [i for share in shares for i in share]
    assert len(everything) == 12 and set(everything) == set(range(10))  # 2 padding repeats, nothing lost


def test_resume_continues_where_the_epoch_stopped_then_starts_afresh() -> None:
    sampler = ResumableShuffle(10, seed=1)
    sampler.set_epoch(2)
    full = list(sampler)
    sampler.resume(2, 6)
    assert list(sampler) == full[6:]
    assert list(sampler) == full, "the offset applies to one iteration only"
    with pytest.raises(ValueError, match="outside"):
        sampler.resume(2, 11)
    with pytest.raises(ValueError, match="empty"):
        ResumableShuffle(0)

"""ResumableShuffle: a permutation per (seed, epoch), sharded across ranks, resumable part-way."""

from __future__ import annotations

import itertools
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


def _blocks(positions: list[int]) -> int:
    """Maximal runs of consecutive positions."""
    return sum(1 for k, p in enumerate(positions) if k == 0 or p != positions[k - 1] + 1)


@pytest.mark.parametrize("group", [2, 3, 6])
def test_a_grouped_epoch_keeps_an_observations_instructions_together_and_visits_each_once(group: int) -> None:
    starts = [0, 5, 6, 12, 15, 20]  # observations of 5, 1, 6, 3 and 5 samples
    sampler = ResumableShuffle(20, seed=2, observation_group=group, observation_starts=starts)
    order = list(sampler)
    assert sorted(order) == list(range(20)) and list(ResumableShuffle(20, 2, group, starts)) == order
    for start, end in itertools.pairwise(starts):
        positions = sorted(order.index(i) for i in range(start, end))
        assert _blocks(positions) <= -(-(end - start) // group), (start, end, positions)
    sampler.set_epoch(1)
    assert sorted(sampler) == list(range(20)) and list(sampler) != order
    sampler.resume(1, 7)
    assert list(sampler) == list(ResumableShuffle(20, 2, group, starts).order(1))[7:]


def test_grouped_ranks_take_contiguous_shares_that_cover_the_epoch() -> None:
    starts = list(range(0, 22, 3))  # seven observations of 3
    whole = ResumableShuffle(21, seed=0, observation_group=3, observation_starts=starts).order(0).tolist()
    shares = []
    for rank in range(2):
        with mock.patch("beacon.data.sampler.rank_and_world", return_value=(rank, 2)):
            shares.append(list(ResumableShuffle(21, seed=0, observation_group=3, observation_starts=starts)))
    assert shares[0] == whole[:11] and shares[1] == whole[11:] + whole[:1]  # one padding repeat, wrapped


def test_grouping_needs_the_observation_starts() -> None:
    with pytest.raises(ValueError, match="observation_starts"):
        ResumableShuffle(10, observation_group=2)
    with pytest.raises(ValueError, match="observation_starts"):
        ResumableShuffle(10, observation_group=2, observation_starts=[0, 4, 9])
    with pytest.raises(ValueError, match=">= 1"):
        ResumableShuffle(10, observation_group=0)

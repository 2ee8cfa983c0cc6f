"""The frozen network's feature cache: it returns what the network returns, runs the network on unseen images only,
keeps the most recently used images within its budget, and forgets when weights load."""

from __future__ import annotations

import pytest
import torch

from beacon.models.image_branch.feature_cache import FeatureCache
from beacon.models.image_branch.timm import TimmImageBranch
from tests.models.test_timm_branch import ARCH, _saved


class Network:
    """images (N, 2) -> images · 3 + 1, recording the batch sizes it was run on."""

    def __init__(self) -> None:
        self.batches: list[int] = []

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        self.batches.append(len(images))
        return images * 3 + 1


def test_only_unseen_images_run_and_the_output_is_the_networks() -> None:
    network, cache = Network(), FeatureCache(budget_mb=1)
    a, b, c = torch.tensor([1.0, 2.0]), torch.tensor([3.0, 4.0]), torch.tensor([5.0, 6.0])
    first = torch.stack([a, b, a])  # a repeated inside one batch runs once
    assert torch.equal(cache(network, first), first * 3 + 1)
    second = torch.stack([c, b, a])
    assert torch.equal(cache(network, second), second * 3 + 1)
    assert network.batches == [2, 1] and (cache.misses, cache.hits) == (3, 3) and len(cache) == 3


def test_the_least_recently_used_image_goes_first_when_the_budget_is_full() -> None:
    network, cache = Network(), FeatureCache(budget_mb=16 / 2**20)  # room for two rows of two float32
    a, b, c = (torch.full((2,), float(v)) for v in (1, 2, 3))
    for image in (a, b, a, c):  # a used again after b, so c pushes b out
        cache(network, image[None])
    assert cache.bytes == 16 and len(cache) == 2
    cache(network, torch.stack([a, c]))
    assert network.batches == [1, 1, 1]
    cache(network, b[None])
    assert network.batches == [1, 1, 1, 1]


def test_a_row_larger_than_the_budget_is_returned_but_not_kept() -> None:
    network, cache = Network(), FeatureCache(budget_mb=4 / 2**20)
    image = torch.ones(1, 2)
    assert torch.equal(cache(network, image), image * 3 + 1) and len(cache) == 0 and cache.bytes == 0
    with pytest.raises(ValueError, match="positive budget"):
        FeatureCache(0)


def test_a_cached_frozen_branch_gives_the_uncached_features_and_forgets_on_load(tmp_path) -> None:
    _, path = _saved(tmp_path)
    kwargs = {"weights": str(path), "out_indices": (1, 2), "encoder_channels": 8}
    cached = TimmImageBranch(1.6, 0.2, ARCH, feature_cache_mb=64, **kwargs)
    plain = TimmImageBranch(1.6, 0.2, ARCH, **kwargs)
    plain.load_state_dict(cached.state_dict())
    views = torch.rand(6, 3, 32, 32)
    with torch.no_grad():
        for batch in (views[:4], views[2:]):  # two views in common
            torch.testing.assert_close(
                cached.run_pretrained(cached._encode, batch), plain.run_pretrained(plain._encode, batch)
            )
    assert (cached.feature_cache.misses, cached.feature_cache.hits) == (6, 2)
    cached.load_state_dict(plain.state_dict())
    assert len(cached.feature_cache) == 0, "new weights: the cached features are forgotten"
    with pytest.raises(ValueError, match="only a frozen network"):
        TimmImageBranch(1.6, 0.2, ARCH, freeze=False, feature_cache_mb=64, **kwargs)

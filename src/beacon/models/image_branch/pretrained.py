"""What the image branches around a pretrained network share: freezing it as the paper freezes DINOv2, and a cache
of the frozen network's features across steps."""

from __future__ import annotations

import torch
from torch import nn

from beacon.models.image_branch.feature_cache import FeatureCache


class PretrainedImageBranch(nn.Module):
    """An image branch whose attribute ``PRETRAINED`` names a pretrained network. With ``self.freeze`` (set
    :meth:`freeze_pretrained` in the constructor) that network gets no gradient, runs without autograd
    (:meth:`run_pretrained`) and stays in eval mode whatever ``train()`` says; the rest of the branch trains. A frozen
    network's features can be cached across steps (:meth:`cache_features`; on the CPU only, forgotten when weights
    load or the branch moves)."""

    PRETRAINED = "backbone"
    freeze: bool
    feature_cache: FeatureCache | None = None

    def pretrained(self) -> nn.Module:
        return getattr(self, self.PRETRAINED)

    def freeze_pretrained(self, freeze: bool) -> None:
        self.freeze = freeze
        if freeze:
            self.pretrained().requires_grad_(False)
            self.pretrained().eval()

    def train(self, mode: bool = True) -> PretrainedImageBranch:
        super().train(mode)
        if self.freeze:
            self.pretrained().eval()
        return self

    def cache_features(self, budget_mb: float) -> None:
        """Keep the frozen network's features of up to ``budget_mb`` MB of recent images (0: no cache)."""
        if budget_mb and not self.freeze:
            raise ValueError("only a frozen network's features can be cached (its weights change as it trains)")
        self.feature_cache = FeatureCache(budget_mb) if budget_mb else None
        if self.feature_cache is not None:
            self.register_load_state_dict_pre_hook(self._forget_features)

    def _forget_features(self, *_hook_args) -> None:
        if self.feature_cache is not None:
            self.feature_cache.clear()

    def _apply(self, fn, recurse: bool = True):
        self._forget_features()
        return super()._apply(fn, recurse)

    def run_pretrained(self, forward, images: torch.Tensor) -> torch.Tensor:
        """``forward(images)`` (a method of the pretrained network), without autograd when it is frozen, from the
        feature cache where there is one and the images are on the CPU."""
        with torch.set_grad_enabled(torch.is_grad_enabled() and not self.freeze):
            if self.feature_cache is None or images.device.type != "cpu":
                return forward(images)
            return self.feature_cache(forward, images)

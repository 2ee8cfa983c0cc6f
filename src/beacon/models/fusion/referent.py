"""``fusion=referent``: find the referred object(s) on the BEV grid, then decode the target in their frame.

Beyond the paper. A landmark instruction ("go behind the red sofa") names an object and a relation to it; the
target is an offset from that object that depends on the relation and on the direction from the agent to the
object. The ConvFuser and the cross-attention fusion have to learn both steps inside convolutions; this fusion
makes them explicit (what it was measured to do: experiments/grounding/README.md):

1. F_BEV pooled to a coarser ``work_size`` grid plus five coordinate channels (x, y, r, cos θ, sin θ), a 1×1
   convolution (``cell_kernel`` a side: 3 lets a cell's features reach its neighbours', where the views put an
   object's visible faces when its centre cell holds none of its pixels) → cell features;
2. ``referents`` reference vectors, each attention-pooled from the LayerNormed instruction token states (the
   query of the pooling comes from [NAV]; ``pool_heads`` heads, each pooling its own share of the channels, so
   that one reference can gather a colour word and a category word at once); each is matched against every cell
   by a dot product times ``match_scale`` and a **softmax over the cells** gives a distribution p_r over where the
   referent is, and its mean position μ_r (metres). The scale sets how peaked p_r can get early in training
   (default: the attention convention 1/√channels). With ``nav_reference``, each reference vector plus a linear map
   of the LayerNormed [NAV] — a path from the words [NAV] holds that needs no head to attend to their tokens;
3. for every cell and referent: p_r / max p_r, and the cell's offset from μ_r along the agent→μ_r direction and
   across it, and its length (÷ extent) — so "behind", "left of" and "between" become fixed patterns in the
   referents' frames;
4. with ``nav_guess``: a distribution over the cells of where the target itself is, a linear map of the
   LayerNormed [NAV] state (``guess_from="nav"``) or of it and the mean of the instruction's token states
   (``"nav_and_tokens"``), and a softmax over the cells (``FusionOutput.guess``, which ``loss.guess_weight``
   supervises with every sample's target), drawn as one more referent's channels — a direct path for targets the
   words fix (the ego family; for the others it can only learn a prior);
4b. with ``offset_guess``: the same direct path in the first referent's frame, for targets the words fix about an
   object (the landmark family): an offset (along, across the agent→μ_1 direction, metres) read off the LayerNormed
   [NAV] by a linear map (``FusionOutput.offset``, which ``loss.offset_weight`` supervises with the target's offset
   from the first referred object), placed at μ_1 as a Gaussian over the cells (σ ``offset_sigma_m``) and drawn as
   one more referent's channels;
5. [cell features, coordinates, referent channels, NAV→BEV map] → 3×3 convolutions with ``dilations`` (the first
   FiLM-modulated by [NAV]) → 1×1 → logits, upsampled bilinearly to G.

With ``name_referent`` (a training aid that leaves the logits as they are, as the paper's decoder's): linear maps to
the catalogue's categories and colours (``FusionOutput.named``) for ``loss.naming_weight``, read off what
``name_from`` says: the LayerNormed [NAV] state (``"nav"``), so that [NAV] — which sets the pooling queries, the FiLM
and the guess — keeps the words of the object the instruction names; or the LayerNormed first reference vector r_1
(``"reference"``), so that the vector matched against the cells keeps them. With ``name_keys`` (the same kind of
aid, on the other side of the match): the same readouts of every working cell's LayerNormed key
(``FusionOutput.key_named``) for ``loss.key_naming_weight``, which takes them at the first referred object's cell, so
that the keys — and F_BEV under them — keep the words the reference asks for.
"""

from __future__ import annotations

import torch
from torch import nn

from beacon.geometry import BEVGrid
from beacon.models.fusion.cell_coordinates import cell_centres, coordinate_channels, referent_frame
from beacon.models.fusion.nav_to_bev import NavToBEV
from beacon.models.fusion.referent_namer import ReferentNamer
from beacon.models.fusion.token_mean import token_mean
from beacon.models.kinds import FusionOutput, Referent
from beacon.registry import register

#: Channels per referent: the normalised distribution, the offset along and across the agent→referent
#: direction, and the offset's length.
REFERENT_CHANNELS = 4
#: What the nav guess reads: the [NAV] state, or it and the mean of the instruction's token states.
GUESS_INPUTS = ("nav", "nav_and_tokens")
#: What the naming aid reads: the [NAV] state, or the first reference vector.
NAMING_INPUTS = ("nav", "reference")


@register("fusion", "referent")
class ReferentFusion(nn.Module):
    """bev (B, C, G, G), nav (B, D), hidden (B, T, D), hidden_mask (B, T) bool (instruction tokens and [NAV])
    -> :class:`FusionOutput` (logits (B, G, G), the :class:`Referent` distributions, which ``loss.referent_weight``
    can supervise, with ``nav_guess`` the guess (B, 1, S²) that ``loss.guess_weight`` can, with ``name_referent`` the
    named logits (read off ``name_from``) for ``loss.naming_weight``, with ``name_keys`` every cell's (B, S², ·) for
    ``loss.key_naming_weight``, with ``offset_guess`` the offset (B, 2) for ``loss.offset_weight``). ``locate``
    returns the referent distributions and positions. See the module docstring."""

    #: It always returns where it locates the named objects (``loss.referent_weight`` may supervise them).
    locates_referents = True

    def __init__(
        self,
        bev_channels: int,
        nav_dim: int,
        grid_size: int,
        grid_extent_m: float,
        grid_cell_m: float,
        work_size: int = 32,
        channels: int = 64,
        referents: int = 2,
        nav_channels: int = 16,
        nav_start_size: int = 8,
        dilations: tuple[int, ...] = (1, 2, 4, 1),
        match_scale: float | None = None,
        nav_guess: bool = False,
        guess_from: str = "nav",
        name_referent: bool = False,
        offset_guess: bool = False,
        offset_sigma_m: float = 0.5,
        pool_heads: int = 1,
        name_from: str = "nav",
        name_keys: bool = False,
        nav_reference: bool = False,
        cell_kernel: int = 1,
    ) -> None:
        super().__init__()
        if grid_size % work_size:
            raise ValueError(f"work_size {work_size} must divide the grid size {grid_size}")
        if referents < 1 or not dilations:
            raise ValueError(f"need at least one referent and one decoder layer, got {referents}, {dilations}")
        grid = BEVGrid(grid_extent_m, grid_cell_m)
        self.grid_size, self.work_size, self.referents, self.extent = grid_size, work_size, referents, grid_extent_m
        self.match_scale = channels**-0.5 if match_scale is None else float(match_scale)
        if self.match_scale <= 0:
            raise ValueError(f"match_scale must be > 0, got {match_scale}")
        if guess_from not in GUESS_INPUTS:
            raise ValueError(f"guess_from must be one of {GUESS_INPUTS}, got {guess_from!r}")
        if guess_from != "nav" and not nav_guess:
            raise ValueError(f"guess_from={guess_from!r} needs nav_guess=true: there is no guess to read it")
        if name_from not in NAMING_INPUTS:
            raise ValueError(f"name_from must be one of {NAMING_INPUTS}, got {name_from!r}")
        if name_from != "nav" and not name_referent:
            raise ValueError(f"name_from={name_from!r} needs name_referent=true: there is no naming to read it")
        if pool_heads < 1 or channels % pool_heads:
            raise ValueError(f"pool_heads must be ≥ 1 and divide channels {channels}, got {pool_heads}")
        if offset_sigma_m <= 0:
            raise ValueError(f"offset_sigma_m must be > 0, got {offset_sigma_m}")
        if cell_kernel < 1 or cell_kernel % 2 == 0:
            raise ValueError(f"cell_kernel must be an odd number ≥ 1 (the cell at the centre), got {cell_kernel}")
        self.guess_from, self.name_from, self.offset_sigma_m = guess_from, name_from, float(offset_sigma_m)
        coords = coordinate_channels(grid, work_size)
        self.register_buffer("coords", coords, persistent=False)
        self.register_buffer("centres", cell_centres(grid, work_size), persistent=False)
        self.cells = nn.Sequential(
            nn.Conv2d(bev_channels + 5, channels, cell_kernel, padding=cell_kernel // 2), nn.GELU()
        )
        self.keys = nn.Conv2d(channels, channels, 1)
        self.text_norm = nn.LayerNorm(nav_dim)
        self.pool_queries = nn.Linear(nav_dim, referents * channels)
        self.pool = nn.MultiheadAttention(channels, pool_heads, kdim=nav_dim, vdim=nav_dim, batch_first=True)
        self.reference = nn.Linear(channels, channels)
        self.nav_reference = nn.Linear(nav_dim, referents * channels) if nav_reference else None
        self.nav_to_bev = NavToBEV(nav_dim, work_size, nav_channels, nav_start_size)
        guess_inputs = nav_dim * (1 + (guess_from == "nav_and_tokens"))
        self.guess = nn.Linear(guess_inputs, work_size * work_size) if nav_guess else None
        self.namer = ReferentNamer(nav_dim if name_from == "nav" else channels) if name_referent else None
        self.key_namer = ReferentNamer(channels) if name_keys else None
        self.offset = nn.Linear(nav_dim, 2) if offset_guess else None
        drawn = referents + bool(nav_guess) + bool(offset_guess)
        width = channels + 5 + REFERENT_CHANNELS * drawn + nav_channels
        self.film = nn.Linear(nav_dim, 2 * channels)
        self.layers = nn.ModuleList()
        for dilation in dilations:
            self.layers.append(
                nn.Sequential(
                    nn.Conv2d(width, channels, 3, padding=dilation, dilation=dilation, bias=False),
                    nn.BatchNorm2d(channels),
                )
            )
            width = channels
        self.out = nn.Conv2d(channels, 1, 1)

    def encode_cells(self, bev: torch.Tensor) -> torch.Tensor:
        """F_BEV (B, C, G, G) -> cell features (B, c, S, S): pooled to the working grid, coordinates appended, a
        ``cell_kernel``-sided convolution (zero-padded)."""
        pooled = nn.functional.adaptive_avg_pool2d(bev, self.work_size)
        return self.cells(torch.cat([pooled, self.coords.to(pooled.dtype).expand(len(bev), -1, -1, -1)], dim=1))

    def locate(
        self, cells: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """cells (B, c, S, S), nav (B, D), hidden (B, T, D), hidden_mask (B, T) -> log_p (B, R, S²)
        log-distributions over the cells, mu (B, R, 2) metres: what ``forward`` locates."""
        return self.match(self.keys(cells).flatten(2), self.reference_vectors(nav, hidden, hidden_mask))

    def reference_vectors(self, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor) -> torch.Tensor:
        """nav (B, D), hidden (B, T, D), hidden_mask (B, T) -> the reference vectors (B, R, c), attention-pooled from
        the LayerNormed token states with queries from the LayerNormed [NAV] (with ``nav_reference``, plus a linear
        map of it)."""
        text, nav_normed = self.text_norm(hidden), self.text_norm(nav)
        queries = self.pool_queries(nav_normed).view(len(nav), self.referents, -1)
        pooled, _ = self.pool(queries, text, text, key_padding_mask=~hidden_mask.bool(), need_weights=False)
        reference = self.reference(pooled)
        if self.nav_reference is not None:
            reference = reference + self.nav_reference(nav_normed).view_as(reference)
        return reference

    def match(self, keys: torch.Tensor, reference: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """keys (B, c, S²), reference (B, R, c) -> log_p (B, R, S²) (a softmax over the cells of the dot products
        times ``match_scale``), mu (B, R, 2) metres."""
        # float32 under autocast too: the distributions over the cells and the losses taken on them
        log_p = torch.log_softmax(self.match_scale * (reference @ keys).float(), dim=-1)
        return log_p, self.mean_position(log_p.exp())

    def mean_position(self, p: torch.Tensor) -> torch.Tensor:
        """p (B, R, S²) distributions over the working cells -> their mean positions (B, R, 2) metres."""
        return p @ self.centres.to(p.dtype)

    def place_offset(self, offset: torch.Tensor, mu: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """offset (B, 2) metres along / across the agent→mu direction, mu (B, 2) -> the placed point's Gaussian over
        the working cells p (B, 1, S²) (σ ``offset_sigma_m``) and the point (B, 1, 2) metres."""
        along_dir, across_dir = referent_frame(mu)
        point = mu + offset[:, :1] * along_dir + offset[:, 1:] * across_dir
        squared = ((self.centres.to(point.dtype)[None] - point[:, None]) ** 2).sum(-1)  # (B, S²)
        p = torch.softmax(-squared / (2 * self.offset_sigma_m**2), dim=-1)
        return p[:, None], point[:, None]

    def referent_channels(self, p: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """p (B, R, S²), mu (B, R, 2) -> (B, 4·R, S, S): per referent p / max p, the offset from mu along and
        across the agent→mu direction, and its length, in units of the grid extent."""
        batch, size = p.shape[0], self.work_size
        peak = p / p.amax(dim=-1, keepdim=True).clamp_min(1e-12)
        along_dir, across_dir = referent_frame(mu)  # (B, R, 2) each
        offset = self.centres.to(mu.dtype)[None, None] - mu[:, :, None]  # (B, R, S², 2)
        along = (offset * along_dir[:, :, None]).sum(-1) / self.extent
        across = (offset * across_dir[:, :, None]).sum(-1) / self.extent
        length = torch.linalg.vector_norm(offset, dim=-1) / self.extent
        channels = torch.stack([peak, along, across, length], dim=2)  # (B, R, 4, S²)
        return channels.reshape(batch, REFERENT_CHANNELS * p.shape[1], size, size)

    def forward(
        self, bev: torch.Tensor, nav: torch.Tensor, hidden: torch.Tensor, hidden_mask: torch.Tensor
    ) -> FusionOutput:
        cells = self.encode_cells(bev)
        coords = self.coords.to(cells.dtype).expand(len(bev), -1, -1, -1)
        reference = self.reference_vectors(nav, hidden, hidden_mask)
        keys = self.keys(cells).flatten(2)  # (B, c, S²)
        log_p, mu = self.match(keys, reference)
        drawn = [cells, coords, self.referent_channels(log_p.exp(), mu)]
        nav_normed = self.text_norm(nav)
        guess = None
        if self.guess is not None:
            read = nav_normed
            if self.guess_from == "nav_and_tokens":
                read = torch.cat([nav_normed, token_mean(self.text_norm(hidden), hidden_mask.bool())], dim=-1)
            guess = Referent(torch.log_softmax(self.guess(read).float(), dim=-1)[:, None], self.centres)
            p_guess = guess.log_p.exp()
            drawn.append(self.referent_channels(p_guess, self.mean_position(p_guess)))
        offset = None
        if self.offset is not None:
            offset = self.offset(nav_normed).float()
            drawn.append(self.referent_channels(*self.place_offset(offset, mu[:, 0])))
        x = torch.cat([*drawn, self.nav_to_bev(nav)], dim=1)
        scale, shift = self.film(nav_normed).chunk(2, dim=-1)
        for k, layer in enumerate(self.layers):
            x = layer(x)
            if k == 0:
                x = x * (1 + scale[:, :, None, None]) + shift[:, :, None, None]
            x = torch.relu(x)
        logits = self.out(x)
        if self.work_size != self.grid_size:
            logits = nn.functional.interpolate(logits, size=self.grid_size, mode="bilinear", align_corners=False)
        named = None
        if self.namer is not None:
            named = self.namer(nav if self.name_from == "nav" else reference[:, 0])
        key_named = None if self.key_namer is None else self.key_namer(keys.transpose(1, 2))
        return FusionOutput(logits[:, 0], Referent(log_p, self.centres), guess, named, offset, key_named)

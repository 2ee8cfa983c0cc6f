"""fusion=referent: a distribution over cells per referent, its mean position, and offsets in its frame."""

from __future__ import annotations

import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.models.fusion.referent import REFERENT_CHANNELS, ReferentFusion

GRID = BEVGrid(6.4, 0.2)  # G = 64, worked at 32 and upsampled


def _fusion() -> ReferentFusion:
    torch.manual_seed(0)
    return ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m).eval()


def _inputs():
    torch.manual_seed(1)
    bev, nav, hidden = torch.randn(2, 8, 64, 64), torch.randn(2, 16), torch.randn(2, 6, 16)
    mask = torch.tensor([[1, 1, 1, 1, 0, 0], [1, 1, 1, 1, 1, 1]], dtype=torch.bool)
    return bev, nav, hidden, mask


def test_each_referent_is_a_distribution_over_the_cells_and_mu_its_mean_position() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion(), _inputs()
    with torch.no_grad():
        log_p, mu = fusion.locate(fusion.encode_cells(bev), nav, hidden, mask)
        referent = fusion(bev, nav, hidden, mask).referent
    p, size = log_p.exp(), fusion.work_size
    assert p.shape == (2, 2, size * size) and mu.shape == (2, 2, 2)
    assert torch.allclose(p.sum(-1), torch.ones(2, 2), atol=1e-5) and (p >= 0).all()
    # the mean position by a naive loop over the cells, each at its centre on the pooled grid
    cell = 2 * GRID.extent_m / size
    expected = torch.zeros(2, 2, 2)
    for k in range(size * size):
        i, j = divmod(k, size)
        centre = torch.tensor([GRID.extent_m - (i + 0.5) * cell, GRID.extent_m - (j + 0.5) * cell])
        expected += p[..., k, None] * centre
        assert torch.allclose(referent.cells[k], centre)  # the output names each cell's centre the same way
    assert torch.allclose(mu, expected, atol=1e-4)
    assert torch.allclose(referent.log_p, log_p)


def test_offsets_are_along_and_across_the_direction_to_the_referent() -> None:
    fusion = _fusion()
    size, extent = fusion.work_size, GRID.extent_m
    cell = 2 * extent / size
    # one referent 2 m straight ahead, one 2 m to the left (on cell centres of the 32-grid: x = 6.4 - (i + 0.5) · 0.4)
    mu = torch.tensor([[[2.2, 0.2], [0.2, 2.2]]])
    p = torch.full((1, 2, size * size), 1.0 / size**2)
    channels = fusion.referent_channels(p, mu).view(1, 2, REFERENT_CHANNELS, size, size)

    def at(x: float, y: float) -> tuple[int, int]:
        return round((extent - x) / cell - 0.5), round((extent - y) / cell - 0.5)

    norm = lambda v: torch.linalg.vector_norm(torch.tensor(v))  # noqa: E731
    u = torch.tensor([2.2, 0.2]) / norm([2.2, 0.2])
    i, j = at(3.0, 0.2)  # 0.8 m further out, on the ray to referent 0 but for its 0.2 m lateral offset
    offset = torch.tensor([3.0 - 2.2, 0.0])
    assert channels[0, 0, 1, i, j] == pytest.approx(float(offset @ u) / extent, abs=1e-5)
    assert channels[0, 0, 2, i, j] == pytest.approx(float(offset @ torch.stack([-u[1], u[0]])) / extent, abs=1e-5)
    assert channels[0, 0, 3, i, j] == pytest.approx(0.8 / extent, abs=1e-5)
    # for the referent on the left, "along" points left and "across" points backwards (its left, seen from us)
    i, j = at(0.2, 3.0)
    assert channels[0, 1, 1, i, j] > 0.1 and abs(channels[0, 1, 2, i, j]) < 0.02
    i, j = at(-0.6, 2.2)
    assert channels[0, 1, 2, i, j] > 0.1 and abs(channels[0, 1, 1, i, j]) < 0.02
    # a uniform distribution is flat after normalising by its peak
    assert torch.allclose(channels[0, :, 0], torch.ones(2, size, size))


def test_padded_token_states_change_nothing_and_an_instruction_token_changes_its_sample_only() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion(), _inputs()
    padded, word = hidden.clone(), hidden.clone()
    padded[0, 4:] = 100.0 * torch.randn(2, 16)
    word[0, 1] = torch.randn(16)
    with torch.no_grad():
        before = fusion(bev, nav, hidden, mask).logits
        assert before.shape == (2, 64, 64)
        assert torch.allclose(before, fusion(bev, nav, padded, mask).logits, atol=1e-5)
        after = fusion(bev, nav, word, mask).logits
    assert (after[0] - before[0]).abs().max() > 1e-4
    assert torch.allclose(after[1], before[1], atol=1e-6)


def test_the_loss_reaches_the_cell_keys_through_the_referent_positions() -> None:
    fusion, (bev, nav, hidden, mask) = _fusion().train(), _inputs()
    fusion(bev, nav, hidden, mask).logits.sum().backward()
    for name in ("keys.weight", "reference.weight", "pool_queries.weight", "film.weight"):
        grad = dict(fusion.named_parameters())[name].grad
        assert grad is not None and grad.abs().sum() > 0, name


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="must divide"):
        ReferentFusion(8, 16, 64, 6.4, 0.2, work_size=24)
    with pytest.raises(ValueError, match="at least one referent"):
        ReferentFusion(8, 16, 64, 6.4, 0.2, referents=0)


def test_match_scale_multiplies_the_match_logits_and_defaults_to_the_attention_convention() -> None:
    bev, nav, hidden, mask = _inputs()
    default, scaled = _fusion(), _fusion()
    scaled.match_scale = 8.0
    assert default.match_scale == 64**-0.5  # channels = 64
    with torch.no_grad():
        cells = default.encode_cells(bev)
        log_p = default.locate(cells, nav, hidden, mask)[0]
        sharp = scaled.locate(cells, nav, hidden, mask)[0]
    # the same logits (up to each row's constant) times 8 / (1/8) = 64
    expected = torch.log_softmax(64 * (log_p - log_p.amax(-1, keepdim=True)), dim=-1)
    assert torch.allclose(sharp, expected, atol=1e-3)
    assert (sharp.exp().amax(-1) > log_p.exp().amax(-1)).all()  # more peaked
    with pytest.raises(ValueError, match="match_scale"):
        ReferentFusion(8, 16, 64, 6.4, 0.2, match_scale=0.0)


def test_the_nav_guess_is_a_distribution_from_nav_alone_drawn_as_one_more_referent() -> None:
    torch.manual_seed(0)
    fusion = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, nav_guess=True).eval()
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        out = fusion(bev, nav, hidden, mask)
        other_scene = fusion(torch.randn_like(bev), nav, torch.randn_like(hidden), mask)
    size = fusion.work_size
    assert out.guess.log_p.shape == (2, 1, size * size) and torch.equal(out.guess.cells, out.referent.cells)
    assert torch.allclose(out.guess.log_p.exp().sum(-1), torch.ones(2, 1), atol=1e-5)
    # a function of [NAV] alone: another scene and other token states leave it as it is
    assert torch.allclose(other_scene.guess.log_p, out.guess.log_p)
    # the decoder's input holds, after the cells, the coordinates and the two referents, the guess drawn as a
    # referent: its distribution's peak-normalised map and the offsets from its mean position, by a naive loop here
    assert fusion.layers[0][0].in_channels == _fusion().layers[0][0].in_channels + REFERENT_CHANNELS
    seen = {}
    fusion.layers[0].register_forward_pre_hook(lambda _, args: seen.__setitem__("x", args[0]))
    with torch.no_grad():
        fusion(bev, nav, hidden, mask)
    start = 64 + 5 + REFERENT_CHANNELS * 2
    drawn = seen["x"][:, start : start + REFERENT_CHANNELS]
    p = out.guess.log_p.exp()[:, 0]  # (B, S²)
    for b in range(2):
        mu = sum(p[b, k] * out.guess.cells[k] for k in range(size * size))
        k = int(p[b].argmax())
        i, j = divmod(k, size)
        assert drawn[b, 0, i, j].item() == pytest.approx(1.0)  # the peak of p / max p
        offset = out.guess.cells[k] - mu
        u = mu / torch.linalg.vector_norm(mu)
        assert drawn[b, 1, i, j].item() == pytest.approx(float(offset @ u) / GRID.extent_m, abs=1e-4)
        assert drawn[b, 3, i, j].item() == pytest.approx(
            float(torch.linalg.vector_norm(offset)) / GRID.extent_m, abs=1e-4
        )
    assert _fusion()(bev, nav, hidden, mask).guess is None
    fusion.train()
    fusion(bev, nav, hidden, mask).logits.sum().backward()
    assert fusion.guess.weight.grad.abs().sum() > 0


def test_the_guess_from_nav_and_tokens_reads_the_mean_token_state_beside_nav() -> None:
    torch.manual_seed(0)
    fusion = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, nav_guess=True, guess_from="nav_and_tokens")
    fusion.eval()
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        out = fusion(bev, nav, hidden, mask)
        # by hand: the LayerNormed [NAV] state and the plain mean of the LayerNormed token states under the mask
        normed = fusion.text_norm(hidden)
        means = torch.stack([normed[b][mask[b].bool()].mean(0) for b in range(len(nav))])
        expected = torch.log_softmax(fusion.guess(torch.cat([fusion.text_norm(nav), means], dim=-1)), dim=-1)
        torch.testing.assert_close(out.guess.log_p[:, 0], expected)
        # the scene does not enter it; the token states do, where the mask lets them
        assert torch.allclose(fusion(torch.randn_like(bev), nav, hidden, mask).guess.log_p, out.guess.log_p)
        hidden_elsewhere = torch.where(mask.bool()[..., None], hidden, torch.randn_like(hidden))
        assert torch.allclose(fusion(bev, nav, hidden_elsewhere, mask).guess.log_p, out.guess.log_p, atol=1e-6)
        assert not torch.allclose(
            fusion(bev, nav, hidden + 1.0 * torch.randn_like(hidden), mask).guess.log_p, out.guess.log_p
        )
    with pytest.raises(ValueError, match="guess_from"):
        ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, nav_guess=True, guess_from="tokens")
    with pytest.raises(ValueError, match="needs nav_guess=true"):
        ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, guess_from="nav_and_tokens")


def test_pool_heads_split_the_channels_and_each_head_pools_the_tokens_by_its_own_softmax() -> None:
    torch.manual_seed(0)
    fusion = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, pool_heads=4).eval()
    bev, nav, hidden, mask = _inputs()
    seen = {}
    fusion.reference.register_forward_hook(lambda _m, inputs, _out: seen.__setitem__("pooled", inputs[0]))
    with torch.no_grad():
        fusion.locate(fusion.encode_cells(bev), nav, hidden, mask)
        pool, channels, heads = fusion.pool, 64, 4
        width = channels // heads
        text = fusion.text_norm(hidden)
        queries = fusion.pool_queries(fusion.text_norm(nav)).view(2, 2, channels)
        expected = torch.zeros(2, 2, channels)
        for b in range(2):
            tokens = [t for t in range(hidden.shape[1]) if mask[b, t]]
            for r in range(2):
                q = queries[b, r] @ pool.q_proj_weight.T + pool.in_proj_bias[:channels]
                for h in range(heads):
                    part = slice(h * width, (h + 1) * width)
                    scores = []
                    for t in tokens:
                        k = text[b, t] @ pool.k_proj_weight.T + pool.in_proj_bias[channels : 2 * channels]
                        scores.append(float(q[part] @ k[part]) / width**0.5)
                    weights = torch.softmax(torch.tensor(scores), dim=0)
                    for w, t in zip(weights, tokens, strict=True):
                        v = text[b, t] @ pool.v_proj_weight.T + pool.in_proj_bias[2 * channels :]
                        expected[b, r, part] += w * v[part]
        expected = expected @ pool.out_proj.weight.T + pool.out_proj.bias
    assert torch.allclose(seen["pooled"], expected, atol=1e-5)
    with pytest.raises(ValueError, match="pool_heads"):
        ReferentFusion(8, 16, 64, 6.4, 0.2, pool_heads=3)  # 64 channels do not split three ways


def test_nav_reference_adds_a_linear_map_of_the_normed_nav_to_each_pooled_reference_vector() -> None:
    torch.manual_seed(0)
    plain = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m).eval()
    with_nav = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, nav_reference=True).eval()
    missing, unexpected = with_nav.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and sorted(missing) == ["nav_reference.bias", "nav_reference.weight"]
    bev, nav, hidden, mask = _inputs()
    with torch.no_grad():
        pooled = plain.reference_vectors(nav, hidden, mask)  # (B, R, c)
        got = with_nav.reference_vectors(nav, hidden, mask)
        normed = (nav - nav.mean(-1, keepdim=True)) / torch.sqrt(nav.var(-1, unbiased=False, keepdim=True) + 1e-5)
        normed = normed * with_nav.text_norm.weight + with_nav.text_norm.bias
        for r in range(2):  # referent r reads rows r·c … (r + 1)·c − 1 of the map
            rows = slice(r * 64, (r + 1) * 64)
            by_hand = pooled[:, r] + normed @ with_nav.nav_reference.weight[rows].T + with_nav.nav_reference.bias[rows]
            torch.testing.assert_close(got[:, r], by_hand, atol=1e-5, rtol=1e-5)
        with_nav.nav_reference.weight.zero_(), with_nav.nav_reference.bias.zero_()
        torch.testing.assert_close(with_nav(bev, nav, hidden, mask).logits, plain(bev, nav, hidden, mask).logits)


def test_cell_kernel_3_makes_each_cell_a_sum_over_its_zero_padded_neighbourhood() -> None:
    torch.manual_seed(0)
    fusion = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, cell_kernel=3).eval()
    bev = _inputs()[0]
    with torch.no_grad():
        cells = fusion.encode_cells(bev)  # (B, c, 32, 32)
        pooled = torch.nn.functional.adaptive_avg_pool2d(bev, 32)
        x = torch.cat([pooled, fusion.coords.expand(2, -1, -1, -1)], dim=1)  # (B, 8 + 5, 32, 32)
        conv = fusion.cells[0]
        for i, j in ((5, 7), (0, 31)):  # an inner cell and a corner, whose outside neighbours count as zero
            total = conv.bias.clone().expand(2, -1).clone()
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    if 0 <= i + di < 32 and 0 <= j + dj < 32:
                        total += x[:, :, i + di, j + dj] @ conv.weight[:, :, di + 1, dj + 1].T
            torch.testing.assert_close(cells[:, :, i, j], torch.nn.functional.gelu(total), atol=1e-5, rtol=1e-5)


def test_only_a_wider_cell_kernel_lets_a_neighbours_features_reach_a_cell() -> None:
    bev = _inputs()[0]
    moved = bev.clone()
    moved[:, :, 20:22, 22:24] += 5.0  # the working cell (10, 11) of the 64 → 32 pooling
    for kernel, reaches in ((1, False), (3, True)):
        torch.manual_seed(0)
        fusion = ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, cell_kernel=kernel).eval()
        with torch.no_grad():
            change = (fusion.encode_cells(moved) - fusion.encode_cells(bev)).abs().sum(1)  # (B, 32, 32)
        assert change[:, 10, 11].min() > 0
        assert bool((change[:, 10, 12] > 0).all()) is reaches and bool((change[:, 9, 10] > 0).all()) is reaches
        assert change[:, 10, 13].max() == 0  # two cells away: out of either kernel's reach


@pytest.mark.parametrize("kernel", [0, 2])
def test_a_cell_kernel_without_a_centre_cell_is_refused(kernel: int) -> None:
    with pytest.raises(ValueError, match="cell_kernel must be an odd number"):
        ReferentFusion(8, 16, GRID.size, GRID.extent_m, GRID.cell_m, cell_kernel=kernel)

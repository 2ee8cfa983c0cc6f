"""fusion.name_referent and loss.naming_weight: [NAV] names the first referred object's category and colour."""

from __future__ import annotations

import math

import pytest
import torch

from beacon.geometry import BEVGrid
from beacon.models.fusion.convfuser import ConvFuserDecoder
from beacon.models.fusion.referent import ReferentFusion
from beacon.models.fusion.referent_namer import COLOUR_CLASSES, reference_classes
from beacon.models.kinds import FusionOutput, HeadOutput, Referent
from beacon.models.loss.region_bce import RegionBCELoss
from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS, first_reference

GRID = BEVGrid(6.4, 0.2)
CATEGORY_NAMES = [c.name for c in CATEGORIES]


def layer_norm(x: torch.Tensor) -> torch.Tensor:
    """LayerNorm over the last dimension by hand (unit weight, zero bias, eps 1e-5)."""
    return (x - x.mean(-1, keepdim=True)) / torch.sqrt(x.var(-1, unbiased=False, keepdim=True) + 1e-5)


def nll(row: torch.Tensor, k: int) -> float:
    """-log softmax(row)[k], by hand."""
    return -(row[k].item() - math.log(row.exp().sum().item()))


def test_the_first_reference_is_the_first_named_category_and_the_colour_word_before_it() -> None:
    assert first_reference("stand behind the brown chair") == ("chair", "brown")
    assert first_reference("walk between the lamp and the red table") == ("lamp", None)
    assert first_reference("go to the left of the red armchair") == ("armchair", "red")
    with pytest.raises(ValueError, match="no catalogue category"):
        first_reference("turn left and walk 2 meters")
    assert reference_classes("stand behind the brown chair") == (
        CATEGORY_NAMES.index("chair"),
        list(COLOURS).index("brown"),
    )
    assert reference_classes("past the sofa and stop") == (CATEGORY_NAMES.index("sofa"), len(COLOURS))
    assert COLOUR_CLASSES[-1] is None and len(COLOUR_CLASSES) == len(COLOURS) + 1


#: The fusions that take ``name_referent``, built small; the referent fusion with its guess, to check it is kept.
NAMING_FUSIONS = {
    "convfuser": lambda **kw: ConvFuserDecoder(8, 16, GRID.size, **kw),
    "referent": lambda **kw: ReferentFusion(
        8, 16, GRID.size, GRID.extent_m, GRID.cell_m, work_size=16, nav_guess=True, **kw
    ),
}


@pytest.mark.parametrize("fusion", sorted(NAMING_FUSIONS))
def test_naming_leaves_the_fusions_outputs_as_they_are_and_reads_nav_alone(fusion: str) -> None:
    torch.manual_seed(0)
    plain, naming = NAMING_FUSIONS[fusion]().eval(), NAMING_FUSIONS[fusion](name_referent=True).eval()
    missing, unexpected = naming.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and all(key.startswith("namer.") for key in missing) and missing
    torch.manual_seed(1)
    bev, nav = torch.randn(2, 8, GRID.size, GRID.size), torch.randn(2, 16)
    hidden, mask = torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)
    with torch.no_grad():
        out = naming(bev, nav, hidden, mask)
        other_scene = naming(torch.randn_like(bev), nav, torch.randn_like(hidden), mask)
        expected = plain(bev, nav, hidden, mask)
    assert isinstance(out, FusionOutput)
    if fusion == "convfuser":  # the paper's decoder returns bare logits without its training aids
        expected = FusionOutput(expected)
    assert expected.named is None
    pairs = [(out.logits, expected.logits)]
    for got, want in ((out.referent, expected.referent), (out.guess, expected.guess)):
        assert (got is None) == (want is None)
        pairs += [] if want is None else [(got.log_p, want.log_p)]
    for got, want in pairs:  # the forward and what it locates, unchanged bit for bit
        torch.testing.assert_close(got, want, rtol=0, atol=0)
    category, colour = out.named
    assert category.shape == (2, len(CATEGORIES)) and colour.shape == (2, len(COLOURS) + 1)
    normed = layer_norm(nav)
    for k, readout in enumerate((naming.namer.category, naming.namer.colour)):
        torch.testing.assert_close(other_scene.named[k], out.named[k])  # [NAV] alone
        with torch.no_grad():
            by_hand = normed @ readout.weight.T + readout.bias
        torch.testing.assert_close(out.named[k], by_hand, atol=1e-5, rtol=1e-5)


def test_region_bce_adds_the_naming_cross_entropy_over_the_landmark_samples_alone() -> None:
    torch.manual_seed(3)
    logits = torch.randn(3, 4, 4)
    named = (torch.randn(3, len(CATEGORIES)), torch.randn(3, len(COLOURS) + 1))
    batch = {
        "region_mask": torch.rand(3, 4, 4) > 0.8,
        "family": ["landmark", "ego", "landmark"],
        "instruction": ["stand behind the brown chair", "turn left and walk 2 meters", "past the sofa and stop"],
    }
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        logits, batch["region_mask"].float(), pos_weight=torch.tensor(10.0)
    )

    chair, sofa = CATEGORY_NAMES.index("chair"), CATEGORY_NAMES.index("sofa")
    brown, none = list(COLOURS).index("brown"), len(COLOURS)
    expected = (nll(named[0][0], chair) + nll(named[0][2], sofa)) / 2 + (
        nll(named[1][0], brown) + nll(named[1][2], none)
    ) / 2
    loss = RegionBCELoss(pos_weight=10.0, naming_weight=0.5)
    output = HeadOutput("heatmap", logits=logits, named=named)
    assert loss(output, batch).item() == pytest.approx(bce.item() + 0.5 * expected, rel=1e-5)
    no_landmark = {**batch, "family": ["ego"] * 3}
    assert loss(output, no_landmark).item() == pytest.approx(bce.item(), rel=1e-6)
    with pytest.raises(ValueError, match="name_referent"):
        loss(HeadOutput("heatmap", logits=logits), batch)
    with pytest.raises(ValueError, match="naming_weight"):
        RegionBCELoss(naming_weight=-1.0)


def test_name_from_reference_reads_the_first_reference_vector_and_trains_the_pooling_not_the_cells() -> None:
    torch.manual_seed(4)
    build = NAMING_FUSIONS["referent"]
    plain, naming = build().eval(), build(name_referent=True, name_from="reference").eval()
    missing, unexpected = naming.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and all(key.startswith("namer.") for key in missing)
    bev, nav = torch.randn(2, 8, GRID.size, GRID.size), torch.randn(2, 16)
    hidden, mask = torch.randn(2, 5, 16), torch.tensor([[True] * 5, [True, True, True, False, True]])
    seen = {}
    naming.reference.register_forward_hook(lambda _m, _i, out: seen.__setitem__("reference", out))
    out = naming(bev, nav, hidden, mask)
    with torch.no_grad():
        expected = plain(bev, nav, hidden, mask)
    torch.testing.assert_close(out.logits, expected.logits, rtol=0, atol=0)
    first = seen["reference"][:, 0].detach()  # (B, c): the vector matched against the cells for referent 1
    normed = layer_norm(first)
    for k, readout in enumerate((naming.namer.category, naming.namer.colour)):
        assert readout.in_features == first.shape[-1]
        torch.testing.assert_close(
            out.named[k], (normed @ readout.weight.T + readout.bias).detach(), atol=1e-5, rtol=1e-5
        )
    with torch.no_grad():  # another scene, the same words: the same naming; other words: another
        torch.testing.assert_close(naming(torch.randn_like(bev), nav, hidden, mask).named[1], out.named[1])
        assert not torch.allclose(naming(bev, nav, torch.randn_like(hidden), mask).named[1], out.named[1])
    (out.named[0].sum() + out.named[1].sum()).backward()
    reached = {name for name, p in naming.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}
    assert {"pool_queries.weight", "reference.weight", "namer.colour.weight"} <= reached
    assert not reached & {"cells.0.weight", "keys.weight", "film.weight", "out.weight"}
    with pytest.raises(ValueError, match="name_from"):
        build(name_referent=True, name_from="keys")
    with pytest.raises(ValueError, match="needs name_referent"):
        build(name_from="reference")


def test_name_keys_reads_every_cells_key_and_leaves_the_logits_as_they_are() -> None:
    torch.manual_seed(5)
    build = NAMING_FUSIONS["referent"]
    plain, naming = build().eval(), build(name_keys=True).eval()
    missing, unexpected = naming.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and missing and all(key.startswith("key_namer.") for key in missing)
    bev, nav = torch.randn(2, 8, GRID.size, GRID.size), torch.randn(2, 16)
    hidden, mask = torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)
    seen = {}
    naming.keys.register_forward_hook(lambda _m, _i, out: seen.__setitem__("keys", out))
    with torch.no_grad():
        out, expected = naming(bev, nav, hidden, mask), plain(bev, nav, hidden, mask)
    torch.testing.assert_close(out.logits, expected.logits, rtol=0, atol=0)
    torch.testing.assert_close(out.referent.log_p, expected.referent.log_p, rtol=0, atol=0)
    assert expected.key_named is None
    category, colour = out.key_named
    assert category.shape == (2, 16 * 16, len(CATEGORIES)) and colour.shape == (2, 16 * 16, len(COLOURS) + 1)
    keys = seen["keys"]  # (B, c, S, S); cell (row i, column j) is entry i·S + j
    for b, i, j in ((0, 0, 0), (1, 3, 11), (1, 15, 2)):
        key = keys[b, :, i, j]
        normed = layer_norm(key)
        for k, readout in enumerate((naming.key_namer.category, naming.key_namer.colour)):
            by_hand = normed @ readout.weight.T + readout.bias
            torch.testing.assert_close(out.key_named[k][b, i * 16 + j], by_hand, atol=1e-5, rtol=1e-5)


def test_key_naming_takes_the_cell_nearest_the_first_referred_object_on_landmark_samples_in_the_grid() -> None:
    torch.manual_seed(6)
    centres = torch.tensor([[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]])  # four cells
    named = (torch.randn(4, 4, len(CATEGORIES)), torch.randn(4, 4, len(COLOURS) + 1))
    batch = {
        "region_mask": torch.zeros(4, 2, 2, dtype=torch.bool),
        "family": ["landmark", "ego", "landmark", "landmark"],
        "instruction": [
            "stand behind the brown chair",
            "turn left and walk 2 meters",
            "walk between the lamp and the red table",
            "go in front of the sofa",
        ],
        # sample 0 nearest cell 2 (+x, −y); sample 2's first object nearest cell 1; sample 3's outside the grid
        "referred_xy": [[[0.8, -0.7]], [], [[-0.4, 0.3], [1.0, 1.0]], [[9.0, 0.0]]],
    }
    logits = torch.zeros(4, 2, 2)

    chair, lamp = CATEGORY_NAMES.index("chair"), CATEGORY_NAMES.index("lamp")
    brown, none = list(COLOURS).index("brown"), len(COLOURS)
    expected = (nll(named[0][0, 2], chair) + nll(named[0][2, 1], lamp)) / 2 + (
        nll(named[1][0, 2], brown) + nll(named[1][2, 1], none)
    ) / 2
    loss = RegionBCELoss(key_naming_weight=2.0, grid_extent_m=3.2)
    output = HeadOutput("heatmap", logits=logits, referent=Referent(torch.zeros(4, 2, 4), centres), key_named=named)
    terms = loss.terms(output, batch)
    assert set(terms) == {"region", "key_naming"}
    assert terms["key_naming"].item() == pytest.approx(2.0 * expected, rel=1e-5)
    outside = {**batch, "family": ["ego", "ego", "ego", "landmark"]}
    assert loss.terms(output, outside)["key_naming"].item() == 0.0
    with pytest.raises(ValueError, match="name_keys"):
        loss(HeadOutput("heatmap", logits=logits), batch)


def test_with_nav_reference_the_naming_reads_the_reference_vector_with_the_nav_term_added() -> None:
    torch.manual_seed(7)
    fusion = NAMING_FUSIONS["referent"](name_referent=True, name_from="reference", nav_reference=True).eval()
    bev, nav = torch.randn(2, 8, GRID.size, GRID.size), torch.randn(2, 16)
    hidden, mask = torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)
    seen = {}
    fusion.reference.register_forward_hook(lambda _m, _i, out: seen.__setitem__("pooled", out))
    with torch.no_grad():
        out = fusion(bev, nav, hidden, mask)
        nav_normed = fusion.text_norm(nav)
        first = seen["pooled"][:, 0] + nav_normed @ fusion.nav_reference.weight[:64].T + fusion.nav_reference.bias[:64]
        normed = layer_norm(first)
        by_hand = normed @ fusion.namer.colour.weight.T + fusion.namer.colour.bias
    torch.testing.assert_close(out.named[1], by_hand, atol=1e-5, rtol=1e-5)

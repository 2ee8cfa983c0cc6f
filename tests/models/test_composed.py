"""Composition: every experiment × ablation composes and builds, each ablation changes what it says, the full
tiny model trains a step on a real batch, and impossible combinations are refused with the reason."""

from __future__ import annotations

import json
import sys

import pytest
import torch

from beacon.config import CONFIG_DIR, compose
from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.geometry import BEVGrid
from beacon.inspect import describe
from beacon.models.composed import CompositionError, build_model
from beacon.sim.procedural.catalogue import CATEGORIES, COLOURS
from tests import processes

ABLATIONS = sorted(p.stem for p in (CONFIG_DIR / "ablation").glob("*.yaml"))
EXPERIMENTS = ["full", "vlm_point_head"]
GRID = BEVGrid(6.4, 0.2)


def report(*overrides: str) -> dict:
    return describe(compose(list(overrides)))


@pytest.fixture(scope="module")
def full_report() -> dict:
    return report("experiment=full")


@pytest.mark.parametrize("experiment", EXPERIMENTS)
@pytest.mark.parametrize("ablation", ABLATIONS)
def test_every_row_composes_and_builds(experiment: str, ablation: str) -> None:
    cfg = compose([f"experiment={experiment}", f"+ablation={ablation}"])
    assert cfg.ablation_name == ablation
    if (experiment, ablation) == ("vlm_point_head", "no_bev_encoder"):
        with pytest.raises(CompositionError, match="needs a point head"):  # a heatmap head with the point loss
            build_model(cfg.model, GRID)
        return
    build_model(cfg.model, GRID)


def _names(rep: dict) -> dict:
    return {kind: c["name"] for kind, c in rep["components"].items()}


@pytest.mark.parametrize(
    ("ablation", "changed", "output", "stages"),
    [
        ("none", {}, "heatmap", ["stage1", "stage2"]),
        ("no_stage1", {}, "heatmap", ["stage2"]),
        ("no_3dpe", {"pos3d": "none"}, "heatmap", ["stage1", "stage2"]),
        ("no_stage1_no_3dpe", {"pos3d": "none"}, "heatmap", ["stage2"]),
        (
            "no_bev_encoder",
            {
                "head": "mlp_heatmap",
                "image_branch": "none",
                "geometry_branch": "none",
                "gate": "none",
                "fusion": "none",
                "scatter": "none",
            },
            "heatmap",
            ["stage1", "stage2"],
        ),
        ("no_bev_output", {"head": "point_xattn", "loss": "point", "fusion": "none"}, "point", ["stage1", "stage2"]),
        (
            "no_bev",
            {
                "head": "point_mlp",
                "loss": "point",
                "image_branch": "none",
                "geometry_branch": "none",
                "gate": "none",
                "fusion": "none",
                "scatter": "none",
            },
            "point",
            ["stage1", "stage2"],
        ),
        ("img_only", {"geometry_branch": "none", "gate": "identity"}, "heatmap", ["stage1", "stage2"]),
        ("geom_only", {"image_branch": "none", "gate": "identity"}, "heatmap", ["stage1", "stage2"]),
        ("no_gate", {"gate": "identity"}, "heatmap", ["stage1", "stage2"]),
    ],
)
def test_each_ablation_changes_exactly_what_it_says(full_report, ablation, changed, output, stages) -> None:
    rep = report("experiment=full", f"+ablation={ablation}")
    full, mine = _names(full_report), _names(rep)
    assert {k: v for k, v in mine.items() if full[k] != v} == changed
    assert rep["output"] == output and rep["stages"] == stages
    for kind, name in changed.items():
        if name == "none":
            assert rep["components"][kind]["trainable_params"] == 0 and rep["components"][kind]["frozen_params"] == 0


def test_vlm_point_head_is_table_one_baseline() -> None:
    rep = report("experiment=vlm_point_head")
    assert _names(rep)["head"] == "point_mlp" and _names(rep)["pos3d"] == "none"
    assert rep["output"] == "point" and rep["stages"] == ["stage2"]


def test_inspect_cli_json() -> None:
    out = processes.run([sys.executable, "-m", "beacon.inspect", "experiment=full", "+ablation=no_gate", "json=true"])
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert set(rep["components"]) == {
        "vlm",
        "pos3d",
        "image_branch",
        "geometry_branch",
        "gate",
        "fusion",
        "head",
        "loss",
        "scatter",
    }
    assert rep["components"]["gate"]["name"] == "identity" and rep["output"] == "heatmap"
    for component in rep["components"].values():
        assert set(component) == {"name", "class", "trainable_params", "frozen_params"}


def test_a_head_without_a_fusion_gets_none_and_the_fusion_choice_changes_nothing() -> None:
    """head=point_xattn takes no fusion: none is built, so whichever fusion the config names, the same seed gives
    the same weights (a fusion built and dropped would consume random numbers before the head)."""
    states = []
    for fusion in ("convfuser", "xattn"):
        torch.manual_seed(0)
        model = build_model(
            compose(["experiment=full", "+ablation=no_bev_output", f"model/fusion={fusion}"]).model, GRID
        )
        assert model.components()["fusion"] is None
        states.append(model.state_dict())
    assert states[0].keys() == states[1].keys()
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])


def test_model_scatter_is_the_backend_of_every_bev_branch() -> None:
    pytest.importorskip("torch_scatter")
    for choice in ("torch", "torch_scatter"):
        model = build_model(compose(["experiment=full", f"model/scatter={choice}"]).model, GRID)
        encoder = model.bev_encoder
        assert model.scatter.name == choice
        assert encoder.image_branch.scatter_backend == encoder.geometry_branch.scatter_backend == choice


def test_incompatible_combinations_are_refused() -> None:
    with pytest.raises(CompositionError, match="needs a point head"):
        build_model(compose(["experiment=full", "model/loss=point"]).model, GRID)
    with pytest.raises(CompositionError, match="needs a heatmap head"):
        build_model(compose(["experiment=full", "model/head=point_mlp"]).model, GRID)
    stage1_loss = compose(["experiment=full", "model/loss=lm"])
    with pytest.raises(CompositionError, match=r"LanguageModellingLoss has no terms\(output, batch\)"):
        build_model(stage1_loss.model, GRID)
    cfg = compose(["experiment=full", "model/image_branch=none", "model/geometry_branch=none", "model/gate=identity"])
    with pytest.raises(CompositionError, match="both BEV branches are off"):
        build_model(cfg.model, GRID)


@pytest.fixture(scope="module")
def tiny_train(tiny_dataset):
    return open_split(tiny_dataset, "train")


@pytest.fixture(scope="module")
def real_batch(tiny_train) -> dict:
    return collate([tiny_train[i] for i in range(4)])


@pytest.mark.parametrize("ablation", ["none", "no_bev_output", "no_bev"])
def test_full_tiny_model_trains_a_step_on_a_real_batch(real_batch, ablation: str) -> None:
    torch.manual_seed(0)
    cfg = compose(["experiment=full", f"+ablation={ablation}"])
    model = build_model(cfg.model, GRID)
    output = model(real_batch)
    loss = model.loss(output.head, real_batch)
    assert torch.isfinite(loss)
    loss.backward()
    for name, parameter in model.named_parameters():
        if parameter.requires_grad:
            assert parameter.grad is not None, f"{name} got no gradient"
    xy = model.predict_xy(output)
    assert xy.shape == (4, 2) and torch.isfinite(xy).all()


def _assert_only_one_kind_differs_from_full(experiment: str, kind: str, name: str) -> None:
    full, other = _names(report("experiment=full")), _names(report(f"experiment={experiment}"))
    assert {k for k in full if full[k] != other[k]} == {kind} and other[kind] == name


def test_full_second_is_full_with_the_second_fpn_decoder_only_and_trains_a_step(real_batch) -> None:
    _assert_only_one_kind_differs_from_full("full_second", "fusion", "convfuser_second")
    torch.manual_seed(0)
    model = build_model(compose(["experiment=full_second"]).model, GRID)
    loss = model.loss(model(real_batch).head, real_batch)
    loss.backward()
    assert model.head.fusion.backbone.stages[1][0].weight.grad.abs().sum() > 0


def test_full_xattn_is_full_with_the_instruction_conditioned_fusion_only() -> None:
    _assert_only_one_kind_differs_from_full("full_xattn", "fusion", "xattn")
    build_model(compose(["experiment=full_xattn"]).model, GRID)
    long = compose(["experiment=full_xattn_long"])
    assert long.model == compose(["experiment=full_xattn"]).model
    assert (long.optim.stage2.max_steps, long.optim.stage2.batch_size) == (1600, 16)


def test_full_referent_rgb_is_full_referent_with_a_sharp_match_and_the_lifted_colours_only() -> None:
    referent, rgb = compose(["experiment=full_referent"]), compose(["experiment=full_referent_rgb"])
    assert (rgb.model.fusion.match_scale, rgb.model.image_branch.raw_colour) == (8.0, True)
    rgb.model.fusion.match_scale, rgb.model.image_branch.raw_colour = referent.model.fusion.match_scale, False
    assert rgb.model == referent.model and rgb.optim == referent.optim and list(rgb.stages) == ["stage1", "stage2"]
    model = build_model(compose(["experiment=full_referent_rgb"]).model, GRID)
    assert model.head.fusion.match_scale == 8.0 and model.bev_encoder.image_branch.raw_colour


def test_every_experiment_and_ablation_takes_only_options_its_components_take() -> None:
    from beacon.models.composed import check_composition

    for experiment in sorted(p.stem for p in (CONFIG_DIR / "experiment").glob("*.yaml")):
        check_composition(compose([f"experiment={experiment}"]).model)
    for ablation in sorted(p.stem for p in (CONFIG_DIR / "ablation").glob("*.yaml")):
        check_composition(compose(["experiment=full", f"+ablation={ablation}"]).model)
    with pytest.raises(CompositionError, match=r"model\.loss: RegionBCELoss takes no option referent_wieght"):
        check_composition(compose(["experiment=full", "+model.loss.referent_wieght=1.0"]).model)


def test_full_guess_is_full_referent_rgb_with_the_nav_guess_the_heads_rate_and_its_schedule_only() -> None:
    rgb, guess = compose(["experiment=full_referent_rgb"]), compose(["experiment=full_guess"])
    assert (guess.model.fusion.nav_guess, guess.model.loss.guess_weight) == (True, 1.0)
    stage2 = guess.optim.stage2
    assert (stage2.max_steps, stage2.batch_size, stage2.head_lr_multiplier, stage2.bev_lr_multiplier) == (
        1200,
        16,
        1.0,
        5.0,
    )
    assert guess.data.loader.observation_group == 4 and guess.train_images.every_n_steps == 0
    guess.model.fusion.nav_guess, guess.model.loss.guess_weight = False, 0.0
    assert guess.model == rgb.model and guess.optim.stage1 == rgb.optim.stage1
    for key in ("max_steps", "batch_size", "head_lr_multiplier"):
        stage2[key] = rgb.optim.stage2[key]
    assert guess.optim == rgb.optim
    assert build_model(compose(["experiment=full_guess"]).model, GRID).head.fusion.guess is not None


def test_full_guess_image_foundation_is_full_guess_with_the_shipped_encoder_on_twice_its_stage2_steps() -> None:
    guess, image = compose(["experiment=full_guess"]), compose(["experiment=full_guess_image_foundation"])
    names, guess_names = (
        _names(report("experiment=full_guess_image_foundation")),
        _names(report("experiment=full_guess")),
    )
    assert {k for k in names if names[k] != guess_names[k]} == {"image_branch"} and names["image_branch"] == "timm"
    assert image.model.image_branch == compose(["experiment=full_image_foundation"]).model.image_branch
    assert image.optim.stage2.max_steps == 2 * guess.optim.stage2.max_steps == 2400
    image.model.image_branch, image.optim.stage2.max_steps = guess.model.image_branch, guess.optim.stage2.max_steps
    assert image.model == guess.model and image.optim == guess.optim
    assert image.data == guess.data and image.train_images == guess.train_images and image.trainer == guess.trainer


def test_full_offset_image_foundation_is_full_guess_image_foundation_with_the_offset_from_the_referent() -> None:
    guess, offset = (
        compose(["experiment=full_guess_image_foundation"]),
        compose(["experiment=full_offset_image_foundation"]),
    )
    assert offset.model.fusion.offset_guess and offset.model.loss.offset_weight == 1.0
    offset.model.fusion.offset_guess, offset.model.loss.offset_weight = False, 0.0
    assert offset.model == guess.model and offset.optim == guess.optim and offset.data == guess.data
    assert offset.experiment_name == "full_offset_image_foundation"
    assert build_model(compose(["experiment=full_offset_image_foundation"]).model, GRID).head.fusion.offset is not None


def test_full_named_image_foundation_is_full_offset_image_foundation_with_the_referents_words_asked_for() -> None:
    offset, named = (
        compose(["experiment=full_offset_image_foundation"]),
        compose(["experiment=full_named_image_foundation"]),
    )
    fusion, loss = named.model.fusion, named.model.loss
    assert (fusion.name_referent, fusion.pool_heads, fusion.nav_reference, fusion.name_keys) == (True, 4, True, True)
    assert fusion.cell_kernel == 3
    assert (loss.naming_weight, loss.key_naming_weight) == (0.1, 1.0)
    for key in ("name_referent", "pool_heads", "nav_reference", "name_keys", "cell_kernel"):
        fusion[key] = offset.model.fusion[key]
    loss.naming_weight, loss.key_naming_weight = offset.model.loss.naming_weight, offset.model.loss.key_naming_weight
    assert named.model == offset.model and named.optim == offset.optim and named.data == offset.data
    assert named.experiment_name == "full_named_image_foundation"
    built = build_model(compose(["experiment=full_named_image_foundation"]).model, GRID).head.fusion
    assert built.nav_reference is not None and built.key_namer is not None and built.namer is not None
    assert built.pool.num_heads == 4 and built.cells[0].kernel_size == (3, 3)


def test_full_image_foundation_is_full_with_the_shipped_frozen_image_encoder_only() -> None:
    from safetensors.torch import load_file

    from beacon import zoo

    _assert_only_one_kind_differs_from_full("full_image_foundation", "image_branch", "timm")
    model = build_model(compose(["experiment=full_image_foundation"]).model, GRID)
    encoder = model.bev_encoder.image_branch.encoder
    shipped = load_file(zoo.verified_file("tiny-image-encoder", "model.safetensors"))
    assert all(torch.equal(encoder.state_dict()[k], v) for k, v in shipped.items())
    assert not any(p.requires_grad for p in encoder.parameters())


def test_full_referent_supervises_the_referent_of_fusion_referent_on_a_real_batch(tiny_train) -> None:
    _assert_only_one_kind_differs_from_full("full_referent", "fusion", "referent")
    torch.manual_seed(0)
    model = build_model(compose(["experiment=full_referent"]).model, GRID)
    assert model.loss.referent_weight == 1.0
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:2]
    real_batch = collate([tiny_train[k] for k in [*landmarks, 0, 1]])
    assert len(landmarks) == 2 and all(len(xy) >= 1 for xy in real_batch["referred_xy"][:2])
    output = model(real_batch)
    assert output.head.referent is not None
    with_referent = model.loss(output.head, real_batch)
    model.loss.referent_weight = 0.0
    region_only = model.loss(output.head, real_batch)
    assert with_referent > region_only  # a cross-entropy is positive
    with_referent.backward()
    assert model.head.fusion.keys.weight.grad.abs().sum() > 0


def test_the_fused_referent_of_the_papers_decoder_reaches_the_loss_and_the_fuser_on_a_real_batch(tiny_train) -> None:
    torch.manual_seed(0)
    overrides = ["experiment=full", "model.fusion.fused_referent=true", "model.loss.referent_weight=1.0"]
    model = build_model(compose(overrides).model, GRID)
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:2]
    real_batch = collate([tiny_train[k] for k in [*landmarks, 0, 1]])
    output = model(real_batch)
    log_p = output.head.referent.log_p
    assert log_p.shape == (4, 1, (GRID.size // 2) ** 2)  # the working grid (work_stride 2)
    terms = model.loss.terms(output.head, real_batch)
    assert set(terms) == {"region", "referent"}
    # by hand: the cross-entropy against a Gaussian (σ = loss.referent_sigma_m) around each landmark's first object
    cells, sigma = output.head.referent.cells, model.loss.referent_sigma_m
    expected = []
    for b, referred in enumerate(real_batch["referred_xy"]):
        if not referred or max(abs(v) for v in referred[0]) >= GRID.extent_m:  # no object, or one off the grid
            continue
        q = torch.softmax(-((cells - torch.tensor(referred[0])) ** 2).sum(-1) / (2 * sigma**2), 0)
        expected.append(-(q * log_p[b, 0]).sum())
    assert len(expected) >= 2
    torch.testing.assert_close(terms["referent"], torch.stack(expected).mean())
    terms["referent"].backward()
    assert model.head.fusion.referent.weight.grad.abs().sum() > 0
    assert model.head.fusion.fuser[0].weight.grad.abs().sum() > 0  # the fuser is what it teaches
    assert model.head.fusion.decoder[0][0].weight.grad is None  # the logits do not read it
    with pytest.raises(CompositionError, match="referent_weight"):
        build_model(compose(["experiment=full", "model.loss.referent_weight=1.0"]).model, GRID)


@pytest.mark.parametrize(
    ("experiment", "expected_terms"),
    [("full_referent", {"region", "referent", "guess"}), ("full", {"region", "guess"})],
)
def test_the_nav_guess_reaches_the_loss_through_the_head_on_a_real_batch(
    tiny_train, experiment: str, expected_terms: set[str]
) -> None:
    torch.manual_seed(0)
    cfg = compose([f"experiment={experiment}", "model.fusion.nav_guess=true", "model.loss.guess_weight=1.0"])
    model = build_model(cfg.model, GRID)
    real_batch = collate([tiny_train[k] for k in range(4)])
    output = model(real_batch)
    assert output.head.guess is not None and output.head.guess.log_p.shape[:2] == (4, 1)
    with_guess = model.loss(output.head, real_batch)
    terms = model.loss.terms(output.head, real_batch)
    assert set(terms) == expected_terms
    torch.testing.assert_close(sum(terms.values()), with_guess)
    logits, region = output.head.logits, real_batch["region_mask"].float()
    p = torch.sigmoid(logits)
    bce = -(10.0 * region * torch.log(p) + (1 - region) * torch.log(1 - p)).mean()  # pos_weight 10 (loss/region_bce)
    torch.testing.assert_close(terms["region"], bce)
    model.loss.guess_weight = 0.0
    assert with_guess > model.loss(output.head, real_batch)  # a cross-entropy is positive
    with_guess.backward()
    assert model.head.fusion.guess.weight.grad.abs().sum() > 0
    with pytest.raises(CompositionError, match="nav_guess"):
        build_model(compose([f"experiment={experiment}", "model.loss.guess_weight=1.0"]).model, GRID)


@pytest.mark.parametrize(
    ("experiment", "terms_expected", "output_layer"),
    [
        ("full", {"region", "naming"}, lambda fusion: fusion.decoder[-1]),
        ("full_guess", {"region", "referent", "guess", "naming"}, lambda fusion: fusion.out),
    ],
)
def test_the_naming_of_the_referent_reaches_the_loss_through_the_head_on_a_real_batch(
    tiny_train, experiment: str, terms_expected: set, output_layer
) -> None:
    torch.manual_seed(0)
    cfg = compose([f"experiment={experiment}", "model.fusion.name_referent=true", "model.loss.naming_weight=1.0"])
    model = build_model(cfg.model, GRID)
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:3]
    real_batch = collate([tiny_train[k] for k in landmarks])
    terms = model.loss.terms(model(real_batch).head, real_batch)
    assert set(terms) == terms_expected and terms["naming"] > 0  # two cross-entropies, each positive
    terms["naming"].backward()
    namer = model.head.fusion.namer
    assert namer.category.weight.grad.abs().sum() > 0 and namer.colour.weight.grad.abs().sum() > 0
    assert output_layer(model.head.fusion).weight.grad is None  # the logits do not read the naming
    with pytest.raises(CompositionError, match="name_referent"):
        build_model(compose([f"experiment={experiment}", "model.loss.naming_weight=1.0"]).model, GRID)


def _terms_on_three_landmarks(tiny_train, overrides: list[str]):
    """The model ``overrides`` compose, its head's output and its loss terms on the first three landmark samples."""
    torch.manual_seed(0)
    model = build_model(compose(overrides).model, GRID)
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:3]
    real_batch = collate([tiny_train[k] for k in landmarks])
    output = model(real_batch).head
    return model, output, model.loss.terms(output, real_batch)


def test_the_offset_from_the_referent_reaches_the_loss_through_the_head_on_a_real_batch(tiny_train) -> None:
    overrides = ["experiment=full_guess", "model.fusion.offset_guess=true", "model.loss.offset_weight=1.0"]
    model, output, terms = _terms_on_three_landmarks(tiny_train, overrides)
    assert set(terms) == {"region", "referent", "guess", "offset"} and terms["offset"] > 0
    assert output.offset.shape == (3, 2)
    terms["offset"].backward()
    assert model.head.fusion.offset.weight.grad.abs().sum() > 0
    with pytest.raises(CompositionError, match="offset_guess"):
        build_model(compose(["experiment=full_guess", "model.loss.offset_weight=1.0"]).model, GRID)
    with pytest.raises(CompositionError, match="offset_guess"):  # the paper's decoder has no offset to read
        build_model(compose(["experiment=full", "model.loss.offset_weight=1.0"]).model, GRID)


def test_the_keys_naming_reaches_the_loss_and_f_bev_through_the_head_on_a_real_batch(tiny_train) -> None:
    overrides = ["experiment=full_guess", "model.fusion.name_keys=true", "model.loss.key_naming_weight=1.0"]
    model, output, terms = _terms_on_three_landmarks(tiny_train, overrides)
    assert set(terms) == {"region", "referent", "guess", "key_naming"} and terms["key_naming"] > 0
    cells = model.head.fusion.work_size**2
    assert output.key_named[0].shape == (3, cells, len(CATEGORIES))
    assert output.key_named[1].shape == (3, cells, len(COLOURS) + 1)
    terms["key_naming"].backward()
    fusion = model.head.fusion
    assert fusion.key_namer.colour.weight.grad.abs().sum() > 0
    assert fusion.keys.weight.grad.abs().sum() > 0 and fusion.cells[0].weight.grad.abs().sum() > 0
    bev_grads = [q.grad for q in model.bev_encoder.parameters() if q.grad is not None]
    assert bev_grads and sum(g.abs().sum() for g in bev_grads) > 0  # the aid reaches F_BEV's encoder
    assert fusion.out.weight.grad is None and fusion.reference.weight.grad is None  # the keys' side alone
    with pytest.raises(CompositionError, match="name_keys"):
        build_model(compose(["experiment=full_guess", "model.loss.key_naming_weight=1.0"]).model, GRID)


def test_under_bf16_autocast_the_decoder_runs_in_bf16_and_the_cell_distributions_and_losses_in_float32(
    tiny_train,
) -> None:
    """What trainer.precision=bf16-mixed does on a CPU: the convolutions in bf16, the softmaxes over the cells and
    every loss term in float32 (a bf16 log-distribution over 4096 cells, or a bf16 target, loses the answer)."""
    torch.manual_seed(0)
    aids = ["model.fusion.name_referent=true", "model.fusion.name_from=reference", "model.loss.naming_weight=1.0"]
    aids += ["model.fusion.name_keys=true", "model.loss.key_naming_weight=1.0", "model.fusion.nav_reference=true"]
    model = build_model(compose(["experiment=full_guess", *aids]).model, GRID)
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:2]
    batch = collate([tiny_train[k] for k in [*landmarks, 0, 1]])
    with torch.autocast("cpu", dtype=torch.bfloat16):
        head = model(batch).head
        terms = model.loss.terms(head, batch)
    assert head.logits.dtype == torch.bfloat16  # the decoder did run in bf16
    assert head.referent.log_p.dtype == head.guess.log_p.dtype == torch.float32
    assert all(named.dtype == torch.float32 for named in (*head.named, *head.key_named))
    assert set(terms) == {"region", "referent", "guess", "naming", "key_naming"}
    assert all(t.dtype == torch.float32 for t in terms.values())
    p, region = torch.sigmoid(head.logits.float()), batch["region_mask"].float()
    bce = -(10.0 * region * torch.log(p) + (1 - region) * torch.log(1 - p)).mean()  # pos_weight 10
    torch.testing.assert_close(terms["region"], bce)
    torch.testing.assert_close(head.referent.log_p.exp().sum(-1), torch.ones(4, head.referent.log_p.shape[1]))
    sum(terms.values()).backward()
    assert all(torch.isfinite(q.grad).all() for q in model.parameters() if q.grad is not None)


def test_stage2_logs_each_term_of_the_loss_and_trains_on_their_sum(tiny_train) -> None:
    from omegaconf import OmegaConf

    from beacon.lit.stages import Stage2Module
    from beacon.models.loss.referent_cross_entropy import referent_loss

    torch.manual_seed(0)
    cfg = compose(["experiment=full_guess", "model.loss.referent_weight=4.0", "model.fusion.guess_from=nav_and_tokens"])
    grid = {"extent_m": GRID.extent_m, "cell_m": GRID.cell_m}
    module = Stage2Module(OmegaConf.to_container(cfg.model, resolve=True), grid, dict(cfg.optim.stage2)).eval()
    assert module.model.head.fusion.guess.in_features == 2 * module.model.vlm.hidden_size
    landmarks = [k for k in range(len(tiny_train)) if tiny_train[k]["family"] == "landmark"][:2]
    batch = collate([tiny_train[k] for k in [*landmarks, 0, 1]])
    logged = {}
    module.log = lambda name, value, **options: logged.setdefault(name, float(value))
    loss = module.training_step(batch, 0)
    assert set(logged) == {"stage2/loss", "stage2/loss_region", "stage2/loss_referent", "stage2/loss_guess"}
    # each logged term against the same forward pass scored by hand (eval mode: the forward is deterministic)
    with torch.no_grad():
        head = module.model(batch).head
    p, region = torch.sigmoid(head.logits), batch["region_mask"].float()
    bce = -(10.0 * region * torch.log(p) + (1 - region) * torch.log(1 - p)).mean()  # pos_weight 10 (loss/region_bce)
    targets = [[xy] for xy in batch["target_xy"].tolist()]
    expected = {
        "region": float(bce),
        "referent": 4.0 * float(referent_loss(head.referent, batch["referred_xy"], 0.4, GRID.extent_m)),
        "guess": float(referent_loss(head.guess, targets, 0.4, GRID.extent_m)),
    }
    for name, value in expected.items():
        assert logged[f"stage2/loss_{name}"] == pytest.approx(value, rel=1e-4), name
    assert logged["stage2/loss"] == pytest.approx(sum(expected.values()), rel=1e-4)
    loss.backward()
    assert module.model.head.fusion.guess.weight.grad.abs().sum() > 0

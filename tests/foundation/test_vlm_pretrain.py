"""``python -m beacon.pretrain pretrain=vlm`` at smoke size: the run folder and its scores, the -hf export that
transformers and ``vlm=internvl_hf`` load unchanged (weights equal to the trained ones, the tokenizer with
<IMG_CONTEXT>), the shipped folder's integrity check, LoRA-only training on top of it, and greedy answers equal to
a one-sample-at-a-time decoding."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from beacon import zoo
from beacon.data import open_split
from beacon.foundation.grounded_qa import KINDS, QA
from beacon.foundation.grounded_views import GroundedViews
from beacon.foundation.vlm import GROUNDING_HEAD, VLMPretraining, prompt_ids
from beacon.models.pos3d.mlp import MLPPositionEncoding3D
from beacon.models.vlm.ego_aligned import IGNORE_INDEX
from beacon.models.vlm.internvl_hf import InternVLHF
from beacon.models.vlm.tokenizer import IMAGE_TOKEN, NAV_TOKEN
from tests.lit.conftest import beacon

pytestmark = pytest.mark.slow  # trains or runs entry points in child processes

SHAPE = {"patch_size": 14, "downsample_ratio": 0.5, "vision_width": 32, "vision_layers": 1, "text_width": 32}
SHAPE |= {"text_layers": 1, "heads": 2}


def _options(data: Path) -> list[str]:
    return [
        f"paths.data_dir={data}",
        "pretrain=vlm",
        *(f"pretrain.vlm.{key}={value}" for key, value in SHAPE.items()),
        "pretrain.train_set.scenes=2",
        "pretrain.train_set.poses_per_scene=4",
        "pretrain.test_set.scenes=1",
        "pretrain.test_set.poses_per_scene=3",
        "pretrain.optim.max_steps=4",
        "pretrain.optim.batch_size=2",
        "pretrain.optim.warmup_steps=1",
        "pretrain.curve_every_n_steps=2",
        "checkpoint.every_n_steps=2",
        "workers=1",
        "pretrain.grounding_weight=1",
    ]


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pretrain-vlm")
    beacon("pretrain", *_options(root / "data"), f"hydra.run.dir={root / 'run'}")
    return root / "run"


def test_the_run_folder_and_its_scores(pretrained) -> None:
    metrics = json.loads((pretrained / "metrics.json").read_text())
    assert metrics["kind"] == "vlm" and metrics["steps"] == 4 and metrics["export"] == "vlm"
    assert [p["step"] for p in metrics["learning_curve"]] == [2, 4]
    for point in metrics["learning_curve"]:
        for key in ("point_in_mask", "point_right_view", "dense_category", "dense_colour", "piece_attention"):
            assert 0 <= point[key] <= 1, key
        assert 0 < point["piece_attention_chance"] <= 1
    assert set(metrics["exact_match"]) <= {*KINDS, "all"} and 0 <= metrics["exact_match"]["all"] <= 1
    assert metrics["pointing"]["questions"] > 0
    assert 0 <= metrics["pointing"]["in_mask"] <= 1 and 0 <= metrics["pointing"]["right_view"] <= 1
    assert all(0 < share <= 1 for share in metrics["majority_answer"].values())
    assert metrics["sets"]["test"]["split"] == "val" and metrics["sets"]["train"]["split"] == "pretrain"


def test_the_dense_loss_weighs_the_patches_without_furniture_by_dense_none_weight() -> None:
    module = VLMPretraining({**SHAPE, "image_size": 28}, {}, dense_weight=1.0, dense_none_weight=0.25)
    instance = torch.full((1, 4, 28, 28), -1)
    instance[0, 0, :14, :14] = 5  # view 0's top-left patch shows the table's piece 5; every other patch shows none
    batch = {"instance": instance, "table_instance": torch.tensor([[5, -1]])}
    batch |= {"table_category": torch.tensor([[2, -1]]), "table_colour": torch.tensor([[6, -1]])}
    patches = torch.randn(4, 4, SHAPE["vision_width"])
    expected = 0.0
    for task, label in (("category", 3), ("colour", 7)):
        nll = -module.dense_heads[task](patches).detach().log_softmax(-1).flatten(0, 1)  # (16 patches, C)
        weights = torch.full((16,), 0.25)
        weights[0] = 1.0
        targets = torch.zeros(16, dtype=torch.long)
        targets[0] = label
        expected += float((weights * nll[torch.arange(16), targets]).sum() / weights.sum())
    assert float(module.dense_loss(batch, patches)) == pytest.approx(expected, rel=1e-5)
    with pytest.raises(ValueError, match="dense_none_weight"):
        VLMPretraining({**SHAPE, "image_size": 28}, {}, dense_none_weight=0.0)


def test_the_grounding_targets_are_the_share_of_the_piece_each_image_token_covers() -> None:
    """28-pixel views, 7-pixel patches, pixel shuffle 0.5: 2 × 2 tokens per view, each a 14 × 14 pixel cell in
    row-major order. Piece 5 fills view 0's top-right cell (196 pixels) and a 7 × 14 strip of view 2's bottom-left
    cell (98): its mass is 2/3 on token 1 and 1/3 on token 2 · 4 + 2 = 10; the empty slot's row is 0."""
    module = VLMPretraining({**SHAPE, "image_size": 28, "patch_size": 7}, {})
    instance = torch.full((1, 4, 28, 28), -1)
    instance[0, 0, :14, 14:] = 5
    instance[0, 2, 14:21, :14] = 5
    instance[0, 3, :, :] = 7  # another piece, not in the table
    tokens = module.piece_tokens({"instance": instance, "table_instance": torch.tensor([[5, -1]])})
    expected = torch.zeros(1, 2, 16)
    expected[0, 0, 1], expected[0, 0, 10] = 2 / 3, 1 / 3
    assert torch.allclose(tokens, expected)


def test_the_grounding_loss_reads_the_first_head_at_the_positions_that_predict_a_grounded_answer() -> None:
    """grounding_slot marks exactly the positions whose next token is a token of a point / view / where / colour /
    category answer (not a count's, not the question's); the loss is −Σ target · log attention of head 0 there,
    computed here by a loop over those positions."""
    torch.manual_seed(0)
    module = VLMPretraining({**SHAPE, "image_size": 28, "patch_size": 7}, {}, grounding_weight=1.0)
    conversations = [
        [QA(0, "count", "how many chair can you see ?", "2"), QA(0, "point", "point to the red chair", "0 : [ ]", 1)],
        [QA(1, "view", "which view shows the blue lamp ?", "front", 0)],
    ]
    tokens = module.sequences(conversations)
    labels, slot = tokens["labels"], tokens["grounding_slot"]
    for row, turns in enumerate(conversations):
        grounded = [turn for turn in turns if turn.kind != "count"]
        answer_lengths = sum(len(module.vlm._words(turn.answer)) + 1 for turn in grounded)
        marked = torch.nonzero(slot[row] >= 0)[:, 0]
        assert len(marked) == answer_lengths
        assert all(labels[row, p + 1] != IGNORE_INDEX for p in marked.tolist())
        assert set(slot[row, marked].tolist()) == {turn.slot for turn in grounded}
    instance = torch.full((2, 4, 28, 28), -1)
    instance[0, 1, :14, :14] = 3  # slot 1 of row 0: view 1's token 0
    instance[1, 3, 14:, 14:] = 9  # slot 0 of row 1: view 3's token 3
    batch = {"instance": instance, "table_instance": torch.tensor([[8, 3], [9, -1]])}
    length = tokens["input_ids"].shape[1]
    attention = torch.softmax(torch.randn(2, SHAPE["heads"], length, length), -1)
    image = torch.nonzero(tokens["input_ids"][0] == module.vlm.image_token_id)[:, 0]
    cell = {(0, 1): 4 * 1 + 0, (1, 0): 4 * 3 + 3}
    terms = [
        -float(attention[row, GROUNDING_HEAD, p, image[cell[(row, int(slot[row, p]))]]].log())
        for row in range(2)
        for p in torch.nonzero(slot[row] >= 0)[:, 0].tolist()
    ]
    loss = module.grounding_loss(batch, tokens, attention)
    assert float(loss) == pytest.approx(sum(terms) / len(terms), rel=1e-5)
    with pytest.raises(ValueError, match="grounding_weight"):
        VLMPretraining({**SHAPE, "image_size": 28}, {}, grounding_weight=-1.0)


def _views_with_one_piece(rgb: torch.Tensor, token: int) -> GroundedViews:
    """One observation of 28-pixel views whose only table piece (instance 5) fills image token ``token``'s
    14 × 14 cell (2 × 2 tokens a view, row-major, views in turn)."""
    instance = torch.full((1, 4, 28, 28), -1, dtype=torch.int16)
    view, row, col = token // 4, (token % 4) // 2, token % 2
    instance[0, view, 14 * row : 14 * row + 14, 14 * col : 14 * col + 14] = 5
    pixels = torch.zeros(1, 2, 4, dtype=torch.int32)
    pixels[0, 0, view] = 196
    return GroundedViews(
        rgb=rgb.numpy(),
        depth=torch.ones(1, 4, 28, 28).numpy(),
        intrinsics=torch.tensor([[14.0, 0, 14], [0, 14.0, 14], [0, 0, 1]]).expand(1, 4, 3, 3).numpy(),
        cam_to_agent=torch.eye(4).expand(1, 4, 4, 4).numpy(),
        instance=instance.numpy(),
        category=torch.tensor([[0, -1]], dtype=torch.int8).numpy(),
        colour=torch.tensor([[0, -1]], dtype=torch.int8).numpy(),
        object_instance=torch.tensor([[5, -1]], dtype=torch.int16).numpy(),
        xy=torch.zeros(1, 2, 2).numpy(),
        pixels=pixels.numpy(),
        point=torch.zeros(1, 2, 4, 2).numpy(),
    )


def test_piece_attention_reads_the_head_where_the_answer_starts_and_its_chance_is_the_pieces_token_share() -> None:
    """Head 0's largest weight over the image tokens at the single-turn prompt's last position (read here from the
    language model's attention on the prompt alone) is token k: a piece filling token k's cell is a hit, the same
    piece one token further a miss; either way its chance level is 1 token of 16. A count question is not asked."""
    torch.manual_seed(0)
    module = VLMPretraining({**SHAPE, "image_size": 28, "patch_size": 7}, {}).eval()
    rgb = torch.randint(0, 255, (1, 4, 28, 28, 3), dtype=torch.uint8)
    question = QA(0, "point", "point to the red chair", "0 : [ ( 0.25 , 0.25 ) ]", 0, 0)
    module.vlm.model.set_attn_implementation("eager")
    ids = torch.tensor([prompt_ids(module.vlm, question.question)])
    views = _views_with_one_piece(rgb, 0)
    batch = {"rgb": rgb.permute(0, 1, 4, 2, 3), "depth": torch.ones(1, 4, 28, 28)}
    batch |= {"intrinsics": torch.from_numpy(views.intrinsics), "cam_to_agent": torch.from_numpy(views.cam_to_agent)}
    with torch.no_grad():
        attention = module.vlm.model.model.language_model(
            inputs_embeds=module.vlm.embed(batch, ids), output_attentions=True
        ).attentions[-1][0, GROUNDING_HEAD, -1]
    module.vlm.model.set_attn_implementation("sdpa")
    k = int(attention[torch.nonzero(ids[0] == module.vlm.image_token_id)[:, 0]].argmax())
    count = QA(0, "count", "how many chair can you see ?", "1")
    for token, hit in ((k, 1.0), ((k + 1) % 16, 0.0)):
        scores = module.piece_attention(_views_with_one_piece(rgb, token), [question, count])
        assert scores == {"piece_attention": hit, "piece_attention_chance": pytest.approx(1 / 16)}, token


def test_the_export_is_an_internvl_hf_folder_that_internvl_hf_loads_exactly(pretrained) -> None:
    from transformers import AutoTokenizer, InternVLForConditionalGeneration

    folder = pretrained / "vlm"
    tokenizer = AutoTokenizer.from_pretrained(folder, local_files_only=True)
    assert tokenizer.convert_tokens_to_ids(IMAGE_TOKEN) != tokenizer.unk_token_id
    plain = InternVLForConditionalGeneration.from_pretrained(folder, local_files_only=True).state_dict()
    width = SHAPE["vision_width"]
    loaded = InternVLHF(MLPPositionEncoding3D(width), str(folder), vision_width=width, dtype="float32")
    assert loaded.tokens_per_view == (112 // 14 // 2) ** 2
    assert loaded.tokenizer.convert_tokens_to_ids(NAV_TOKEN) != tokenizer.unk_token_id
    trained = torch.load(pretrained / "pretrain" / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    state = loaded.model.state_dict()
    assert len(plain) == len([k for k in trained if k.startswith("vlm.model.")]) > 0
    for name, tensor in plain.items():
        assert torch.equal(trained[f"vlm.model.{name}"], tensor), name
        stem, _, leaf = name.rpartition(".")
        key = name if name in state else f"{stem}.base_layer.{leaf}"  # LoRA wraps the targeted layers
        assert torch.equal(state[key], tensor), name
    parts = loaded.trained_parts()
    assert parts["vision_tower"] == 0 and parts["language_model"] == 0
    assert parts["lora"] > 0 and parts["projector"] > 0 and parts["new_token_rows"] == loaded.hidden_size


def test_a_shipped_vlm_folder_is_checked_file_by_file(pretrained, tmp_path) -> None:
    from beacon.pretrain import ship

    target = ship(pretrained / "vlm", "tiny-vlm-test", zoo_dir=tmp_path)
    listed = set(zoo.card("tiny-vlm-test", tmp_path)["files"])
    assert {"config.json", "model.safetensors", "tokenizer.json", "tokenizer_config.json"} <= listed
    assert zoo.verified_folder("tiny-vlm-test", tmp_path) == target
    (target / "extra.bin").write_bytes(b"0")
    with pytest.raises(zoo.ZooIntegrityError, match=r"does not list: extra\.bin"):
        zoo.verified_folder("tiny-vlm-test", tmp_path)
    (target / "extra.bin").unlink()
    config = json.loads((target / "config.json").read_text())
    (target / "config.json").write_text(json.dumps({**config, "image_token_id": 0}))
    with pytest.raises(zoo.ZooIntegrityError, match=r"config\.json"):
        zoo.verified_folder("tiny-vlm-test", tmp_path)


def test_lora_only_in_the_foundation_experiment(pretrained) -> None:
    report = json.loads(
        beacon(
            "inspect",
            "experiment=full_foundation",
            f"model.vlm.pretrained_path={pretrained / 'vlm'}",
            f"model.vlm.vision_width={SHAPE['vision_width']}",
            "json=true",
        ).stdout
    )
    parts = report["vlm_trained_parts"]
    assert parts["vision_tower"] == 0 and parts["language_model"] == 0 and parts["lora"] > 0
    assert report["components"]["image_branch"]["name"] == "timm"


def test_the_shipped_vlm_builds_the_foundation_experiment_with_lora_only() -> None:
    """experiment=full_foundation as shipped: the zoo's tiny-vlm, checked against its card, frozen under LoRA."""
    report = json.loads(beacon("inspect", "experiment=full_foundation", "json=true").stdout)
    parts = report["vlm_trained_parts"]
    assert parts["vision_tower"] == 0 and parts["language_model"] == 0 and parts["lora"] > 0
    assert report["components"]["vlm"]["name"] == "internvl_hf" and report["components"]["vlm"]["frozen_params"] > 0


def test_batched_greedy_answers_equal_one_at_a_time_decoding() -> None:
    torch.manual_seed(0)
    module = VLMPretraining({"image_size": 28, **SHAPE}, {"lr": 0.0, "weight_decay": 0.0, "warmup_steps": 0}).eval()
    batch = {
        "rgb": torch.randint(0, 255, (3, 4, 3, 28, 28), dtype=torch.uint8),
        "depth": torch.rand(3, 4, 28, 28) + 0.5,
        "intrinsics": torch.tensor([[14.0, 0, 14], [0, 14.0, 14], [0, 0, 1]]).expand(3, 4, 3, 3),
        "cam_to_agent": torch.eye(4).expand(3, 4, 4, 4),
    }
    questions = ["point to the red chair", "what colour is the table ?", "how many lamp can you see ?"]
    batched = module.generate(batch, questions, max_new_tokens=5)
    eos = module.vlm.tokenizer.eos_token_id
    for k, question in enumerate(questions):
        ids = module.prompt(question)
        one = {key: value[k : k + 1] for key, value in batch.items()}
        for _ in range(5):
            logits = module.logits(one, torch.tensor([ids]), torch.ones(1, len(ids), dtype=torch.long))
            token = int(logits[0, -1].argmax())
            if token == eos:
                break
            ids.append(token)
        assert batched[k] == module.vlm.tokenizer.decode(ids[len(module.prompt(question)) :]), question


@pytest.mark.parametrize("mode", ["all_views", "oracle_view"])
def test_the_zero_shot_pointer_is_scored_like_its_own_answers_as_a_jsonl(pretrained, tiny_dataset, tmp_path, mode):
    """baseline=foundation_vlm asks the VLM about every val sample and scores its points; its answers.jsonl, scored
    as an external model's, gives the same metrics — the pointer goes through the protocol and nothing else."""
    common = [f"data.root={tiny_dataset}", "split=val"]
    beacon(
        "eval",
        "baseline=foundation_vlm",
        f"baseline.path={pretrained / 'vlm'}",
        f"baseline.mode={mode}",
        *common,
        f"out={tmp_path / 'pointer'}",
    )
    answers = (tmp_path / "pointer" / "answers.jsonl").read_text().splitlines()
    assert len(answers) == len(open_split(tiny_dataset, "val"))
    beacon(
        "eval",
        "baseline=jsonl",
        f"baseline.path={tmp_path / 'pointer' / 'answers.jsonl'}",
        *common,
        f"out={tmp_path / 'jsonl'}",
    )
    pointer, jsonl = (json.loads((tmp_path / name / "metrics.json").read_text()) for name in ("pointer", "jsonl"))
    assert pointer["baseline"]["mode"] == mode and pointer["baseline"]["name"] == "foundation_vlm"
    if mode == "all_views":  # an oracle_view answer naming a view it was not shown is discarded; a JSONL keeps it
        assert pointer["val"] == jsonl["val"]
    assert 0 <= pointer["val"]["geo_acc@1.0"] <= 100


def test_continued_pretraining_starts_from_the_saved_weights_and_refuses_another_architecture(tmp_path) -> None:
    """pretrain.init_from: load_hf of a save_hf folder gives back every VLM weight exactly (not the fresh module's
    own random ones); a folder of other shapes is refused by name, not loaded in part."""
    torch.manual_seed(0)
    saved = VLMPretraining({"image_size": 28, **SHAPE}, {})
    saved.save_hf(tmp_path / "vlm")
    torch.manual_seed(1)
    fresh = VLMPretraining({"image_size": 28, **SHAPE}, {})
    before = {k: v.clone() for k, v in fresh.vlm.model.state_dict().items()}
    expected = saved.vlm.model.state_dict()
    assert any(not torch.equal(before[k], expected[k]) for k in expected)
    fresh.load_hf(tmp_path / "vlm")
    loaded = fresh.vlm.model.state_dict()
    assert loaded.keys() == expected.keys()
    assert all(torch.equal(loaded[k], expected[k]) for k in expected)
    wider = VLMPretraining({"image_size": 28, **SHAPE, "text_width": 64}, {})
    with pytest.raises(ValueError, match="another architecture"):
        wider.load_hf(tmp_path / "vlm")

"""Samples that share an observation: the model encodes the views once and gives every sample exactly what the
per-sample forward gives it — outputs, and gradients when batch norm uses its running statistics."""

from __future__ import annotations

import pytest
import torch

from beacon.config import compose
from beacon.data.datamodule import collate
from beacon.data.store import open_split
from beacon.geometry import BEVGrid
from beacon.models.composed import build_model
from beacon.models.observations import distinct_observations

GRID = BEVGrid(6.4, 0.2)


@pytest.fixture(scope="module")
def shared_batch(tiny_dataset) -> dict:
    """Two instructions of each of three observations, interleaved, plus one observation asked once."""
    split = open_split(tiny_dataset, "train")
    starts = split.observation_starts
    many = [k for k in range(len(starts) - 1) if starts[k + 1] - starts[k] >= 2][:3]
    single = next(k for k in range(len(starts) - 1) if k not in many)
    picks = [starts[k] + j for j in range(2) for k in many] + [starts[single]]
    return collate([split[i] for i in picks])


def test_collate_labels_each_sample_with_its_observation(shared_batch) -> None:
    assert shared_batch["observation"].tolist() == [0, 1, 2, 0, 1, 2, 3]
    first, inverse = distinct_observations(shared_batch)
    assert first.tolist() == [0, 1, 2, 6] and inverse.tolist() == [0, 1, 2, 0, 1, 2, 3]
    # Labels, not positions: a sub-batch (the evaluation re-asks some samples) stays valid.
    first, inverse = distinct_observations({"observation": torch.tensor([5, 3, 5])})
    assert first.tolist() == [1, 0] and inverse.tolist() == [1, 0, 1]
    assert distinct_observations({"observation": torch.arange(4)}) is None
    assert distinct_observations({}) is None


def _per_sample(batch: dict) -> dict:
    return {k: v for k, v in batch.items() if k != "observation"}


@pytest.mark.parametrize("experiment", ["full", "full_foundation"])
def test_shared_views_give_the_per_sample_outputs_and_gradients(shared_batch, experiment: str) -> None:
    model = build_model(compose([f"experiment={experiment}"]).model, GRID).eval()  # no dropout, running BN stats
    seen: list[int] = []
    model.bev_encoder.register_forward_hook(lambda _m, inputs, _o: seen.append(inputs[0].shape[0]))
    model.vlm.model.model.vision_tower.register_forward_hook(
        lambda _m, _i, kwargs, _o: seen.append(kwargs["pixel_values"].shape[0] // 4), with_kwargs=True
    )
    gradients = []
    for batch in (shared_batch, _per_sample(shared_batch)):
        model.zero_grad(set_to_none=True)
        output = model(batch)
        model.loss(output.head, batch).backward()
        gradients.append((output.head.logits.detach(), {n: p.grad for n, p in model.named_parameters()}))
    assert seen == [4, 4, 7, 7], "the VLM and the BEV encoder see the shared batch's four observations once each"
    (shared_logits, shared_grads), (logits, grads) = gradients
    torch.testing.assert_close(shared_logits, logits, rtol=1e-5, atol=1e-5)
    assert shared_grads.keys() == grads.keys()
    for name, grad in grads.items():
        if grad is None:
            assert shared_grads[name] is None, name
        else:
            torch.testing.assert_close(shared_grads[name], grad, rtol=1e-4, atol=1e-6, msg=name)


def test_the_language_model_runs_the_prompts_common_prefix_once_per_observation(shared_batch) -> None:
    """Stage 1's prompt (views, instruction, answer): the prefix runs on the four observations, the rest on the
    seven prompts, and the states, the answer's logits and every gradient equal the prompts run one by one."""
    vlm = build_model(compose(["experiment=full"]).model, GRID).vlm.eval()  # no dropout
    lengths: list[tuple[int, int]] = []
    vlm.model.model.language_model.register_forward_hook(
        lambda _m, _i, kwargs, _o: lengths.append(tuple(kwargs["inputs_embeds"].shape[:2])), with_kwargs=True
    )
    answers = [f"({k}.5, -{k}.0)" for k in range(7)]  # different lengths, as Stage 1's answers have
    runs = []
    for batch in (shared_batch, _per_sample(shared_batch)):
        vlm.zero_grad(set_to_none=True)
        out = vlm(batch, answers=answers)
        answer = out.labels != -100
        (out.logits[answer].logsumexp(-1).sum() + out.nav.square().sum()).backward()
        real = vlm.tokenize(batch["instruction"], answers)["attention_mask"].bool()
        runs.append((out, answer, real, {n: p.grad for n, p in vlm.named_parameters() if p.grad is not None}))
    prefix, total = len(vlm._prefix), runs[1][0].hidden.shape[1]
    assert lengths == [(4, prefix), (7, total - prefix), (7, total)]
    (shared, answer, real, shared_grads), (alone, answer_alone, real_alone, grads) = runs
    assert torch.equal(answer, answer_alone) and torch.equal(real, real_alone)
    torch.testing.assert_close(shared.nav, alone.nav, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(shared.hidden[real], alone.hidden[real], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(shared.logits[answer], alone.logits[answer], rtol=1e-5, atol=1e-5)
    assert shared_grads.keys() == grads.keys() and any("lora_" in n for n in grads)
    for name, grad in grads.items():
        # The two sum in different orders, so the tolerance is relative to the gradient's size: in float32 the
        # keys' weights differ by up to 1.7e-5 of it on one CPU (AVX2) and 1e-5 on another; a position off by one
        # differs by far more.
        scale = grad.abs().max().item()
        torch.testing.assert_close(shared_grads[name], grad, rtol=1e-4, atol=5e-5 * scale + 1e-8, msg=name)


def test_with_gradient_checkpointing_the_prompts_run_whole_and_still_agree(shared_batch) -> None:
    """Checkpointing drops the language model's cache in training: the shared prefix must not be used then (the
    rest of each prompt would see none of it). Train mode with dropout off, so both sides are deterministic."""
    vlm = build_model(compose(["experiment=full"]).model, GRID).vlm.train()
    for module in vlm.modules():
        if isinstance(module, torch.nn.Dropout):
            module.p = 0.0
    vlm.model.model.language_model.gradient_checkpointing_enable()
    lengths: list[int] = []
    vlm.model.model.language_model.register_forward_hook(
        lambda _m, _i, kwargs, _o: lengths.append(kwargs["inputs_embeds"].shape[0]), with_kwargs=True
    )
    shared, alone = vlm(shared_batch).nav, vlm(_per_sample(shared_batch)).nav
    assert lengths == [7, 7], "each prompt ran whole"
    torch.testing.assert_close(shared, alone, rtol=1e-5, atol=1e-5)

"""Contract of ``vlm``: F_NAV (B, D) at the [NAV] token whatever the padding, hidden states with the instruction
mask, Stage-1 labels on the answer only, gradients to every trainable parameter and none to frozen ones."""

from __future__ import annotations

import torch

from beacon.geometry import rig

KIND = "vlm"


def synthetic_batch(batch: int = 2, size: int = 112) -> dict:
    intrinsics, cam_to_agent = rig(size=(size, size))
    rows = torch.arange(size, dtype=torch.float32) + 0.5
    down = (rows - size / 2) / (size / 2)
    floor = torch.where(down > 0, 1.25 / down.clamp_min(1e-6), torch.zeros_like(down))
    depth = floor.view(1, 1, size, 1).expand(batch, 4, size, size).contiguous()
    return {
        "rgb": torch.randint(0, 256, (batch, 4, 3, size, size), dtype=torch.uint8),
        "depth": depth,
        "intrinsics": intrinsics.expand(batch, 4, 3, 3),
        "cam_to_agent": cam_to_agent.expand(batch, 4, 4, 4),
        "instruction": ["go behind the red sofa", "turn left and move forward 2 meters and then stop by the plant"][
            :batch
        ],
        "stage1_answer": [
            "Move towards the Front region with a big step.",
            "Move towards the Left region with a small step.",
        ][:batch],
    }


def check(component) -> None:
    batch = synthetic_batch()
    out = component(batch)
    d = component.hidden_size
    assert out.nav.shape == (2, d) and out.hidden.shape[0] == 2 and out.hidden.shape[2] == d
    assert out.hidden_mask.shape == out.hidden.shape[:2]
    # Padding-safe [NAV] gather: the shorter prompt alone gives the same F_NAV as inside the padded batch.
    component.eval()
    with torch.no_grad():
        both = component(batch).nav
        alone = component({k: v[:1] for k, v in batch.items()}).nav
    assert torch.allclose(both[0], alone[0], atol=1e-4), "F_NAV moved with padding"
    component.train()
    stage1 = component(batch, answers=batch["stage1_answer"])
    tokens = component.tokenize(batch["instruction"], batch["stage1_answer"])
    answer_tokens = (tokens["labels"] != -100).sum(1)
    expected = torch.tensor(
        [len(component.tokenizer(a, add_special_tokens=False)["input_ids"]) + 1 for a in batch["stage1_answer"]]
    )
    assert torch.equal(answer_tokens, expected), "labels must cover exactly the answer and the end token"
    loss = torch.nn.functional.cross_entropy(
        stage1.logits[:, :-1].flatten(0, 1), stage1.labels[:, 1:].flatten(), ignore_index=-100
    )
    loss.backward()
    for name, parameter in component.named_parameters():
        if parameter.requires_grad:
            assert parameter.grad is not None, f"trainable {name} got no gradient"
        else:
            assert parameter.grad is None, f"frozen {name} got a gradient"

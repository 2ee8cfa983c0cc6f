"""The pretrained tiny VLM as a zero-shot image-space pointing model: the RoboPoint / RoboRefer-style rows of the
paper's Table I, scored by beacon.baselines.image_space's protocol like any external model.

It is asked ``point to {instruction}`` — the navigation instruction as it is, in the pointing question's form it
was pretrained on (it never saw a navigation target) — and answers ``"v : [ ( u , v ) ]"``. It always sees four
view slots; a view the protocol does not show it (``oracle_view``) is black.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from beacon import zoo
from beacon.baselines.image_space import ImagePoint
from beacon.baselines.scoring import image_points
from beacon.foundation.grounded_qa import compact
from beacon.foundation.vlm import generate
from beacon.models.pos3d.none import NoPositionEncoding3D
from beacon.models.vlm.internvl_hf import InternVLHF

QUESTION = "point to {instruction}"


class FoundationPointer:
    """An :class:`~beacon.baselines.image_space.ImagePointPredictor` over a pretrained -hf VLM folder (a path, or a
    shipped name such as ``tiny-vlm``); its answers, spaces removed as the answer parser reads them, are kept in
    ``answers``."""

    def __init__(self, path: str, views: int = 4) -> None:
        folder = zoo.verified_folder(path) if zoo.is_entry(path) else Path(path).expanduser()
        width = json.loads((folder / "config.json").read_text())["vision_config"]["hidden_size"]
        self.vlm = InternVLHF(NoPositionEncoding3D(), str(folder), vision_width=width, lora_rank=0, dtype="float32")
        self.vlm.eval()
        self.views = views
        self.answers: list[str] = []

    def __call__(self, views: Sequence[tuple[int, np.ndarray]], instruction: str) -> list[ImagePoint]:
        height, width = views[0][1].shape[:2]
        rgb = torch.zeros(1, self.views, 3, height, width, dtype=torch.uint8)
        for index, image in views:
            rgb[0, index] = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1)
        batch = {
            "rgb": rgb,
            "depth": torch.ones(1, self.views, height, width),  # unused: the pointer has no 3D position encoding
            "intrinsics": torch.eye(3).expand(1, self.views, 3, 3),
            "cam_to_agent": torch.eye(4).expand(1, self.views, 4, 4),
        }
        answer = compact(generate(self.vlm, batch, [QUESTION.format(instruction=instruction.lower())])[0])
        self.answers.append(answer)
        return image_points({"answer": answer})

"""Where a VLM's grounding head looks: :meth:`beacon.foundation.vlm.VLMPretraining.piece_attention` of a shipped or
saved -hf VLM on the test questions that ``python -m beacon.pretrain pretrain=vlm`` scores at its curve points (its
``pretrain.test_set``, ``test_turns`` and ``caption_share``, read from the config), so that a VLM pretrained without
the grounding loss has the same measurement as one pretrained with it. The VLM must have ``pretrain.vlm``'s
architecture (:meth:`~beacon.foundation.vlm.VLMPretraining.load_hf` refuses another).

    python experiments/foundation/piece_attention.py tiny-vlm --out FILE.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from beacon import zoo
from beacon.config import CONFIG_DIR
from beacon.foundation import grounded_views
from beacon.foundation.grounded_qa import question_set
from beacon.foundation.render_set import SetSpec
from beacon.foundation.vlm import VLMPretraining


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("vlm", help="a shipped VLM's name (e.g. tiny-vlm) or a -hf folder")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("pretrain", overrides=["pretrain=vlm"])
    spec = cfg.pretrain
    module = VLMPretraining(OmegaConf.to_container(spec.vlm, resolve=True), {})
    module.load_hf(zoo.verified_folder(args.vlm) if zoo.is_entry(args.vlm) else Path(args.vlm))
    test_set = SetSpec(**OmegaConf.to_container(spec.test_set, resolve=True))
    views = grounded_views.load_or_render(test_set, Path(str(cfg.paths.data_dir)) / "pretrain")
    questions = [
        qa
        for turns in question_set(views, int(spec.test_turns), int(cfg.seed) + 1, float(spec.caption_share))
        for qa in turns
    ]
    out = {"vlm": args.vlm, "questions": len(questions), **module.piece_attention(views, questions)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

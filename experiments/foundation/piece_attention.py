"""Where a VLM's grounding head looks: :meth:`beacon.foundation.vlm.VLMPretraining.piece_attention` of a shipped or
saved -hf VLM on the test questions ``python -m beacon.pretrain pretrain=vlm`` scores at its curve points (the
benchmark's 40 val houses, 5 poses each, 6 questions, seed 1, half of them opening with a caption), so that a VLM
pretrained without the grounding loss has the same measurement as one pretrained with it.

    python experiments/foundation/piece_attention.py tiny-vlm --out FILE.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from beacon import zoo
from beacon.foundation import grounded_views
from beacon.foundation.grounded_qa import question_set
from beacon.foundation.render_set import SetSpec
from beacon.foundation.vlm import VLMPretraining

TEST_SET = SetSpec("val", 40, 5, seed=0, image_size=112)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("vlm", help="a shipped VLM's name (e.g. tiny-vlm) or a -hf folder")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    folder = zoo.verified_folder(args.vlm) if zoo.is_entry(args.vlm) else Path(args.vlm)
    shape = json.loads((folder / "config.json").read_text())
    vision, text = shape["vision_config"], shape["text_config"]
    module = VLMPretraining(
        {
            "image_size": vision["image_size"][0],
            "patch_size": vision["patch_size"][0],
            "downsample_ratio": shape["downsample_ratio"],
            "vision_width": vision["hidden_size"],
            "vision_layers": vision["num_hidden_layers"],
            "text_width": text["hidden_size"],
            "text_layers": text["num_hidden_layers"],
            "heads": text["num_attention_heads"],
        },
        {},
    )
    module.load_hf(folder)
    views = grounded_views.load_or_render(TEST_SET, "data/pretrain")
    questions = [qa for turns in question_set(views, 6, 1, 0.5) for qa in turns]
    out = {"vlm": args.vlm, "questions": len(questions), **module.piece_attention(views, questions)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

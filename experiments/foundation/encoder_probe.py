"""The linear probe of :mod:`beacon.foundation.image_encoder` on any saved image encoder: fresh linear maps on its
frozen features of ``pretrain.probe.train_set``, scored per pixel on ``pretrain.probe.test_set`` (the benchmark's
val houses), exactly as ``python -m beacon.pretrain`` scores the encoder it trains, so that an encoder pretrained
before a column was added to the probe has the same measurement as one trained after. The architecture is read
from the config (``pretrain.encoder``); :func:`~beacon.models.image_branch.timm.load_encoder_weights` refuses a
file saved from another one.

    python experiments/foundation/encoder_probe.py tiny-image-encoder --out FILE.json [pretrain overrides]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from beacon.config import CONFIG_DIR
from beacon.foundation.image_encoder import DenseImages, features_and_labels, linear_probe
from beacon.foundation.render_set import SetSpec, load_or_render
from beacon.models.image_branch.timm import DenseTimmEncoder, load_encoder_weights


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("weights", help="a shipped encoder's name (e.g. tiny-image-encoder) or a .safetensors file")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("overrides", nargs="*", help="overrides of the pretrain config, as beacon.pretrain takes")
    args = parser.parse_intermixed_args()
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("pretrain", overrides=["pretrain=image_encoder", *args.overrides])
    spec = cfg.pretrain
    encoder = DenseTimmEncoder(spec.encoder.model_name, tuple(spec.encoder.out_indices), int(spec.encoder.channels))
    load_encoder_weights(encoder, args.weights)
    cache = Path(str(cfg.paths.data_dir)) / "pretrain"
    sets = {
        name: DenseImages(load_or_render(SetSpec(**OmegaConf.to_container(node, resolve=True)), cache, 1))
        for name, node in (("train", spec.probe.train_set), ("test", spec.probe.test_set))
    }
    probe = linear_probe(
        features_and_labels(encoder, sets["train"]),
        features_and_labels(encoder, sets["test"]),
        steps=int(spec.probe.steps),
        max_train_pixels=int(spec.probe.max_train_pixels),
        seed=int(cfg.seed),
    )
    out = {"weights": args.weights, "probe": probe}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

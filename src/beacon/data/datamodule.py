"""The LightningDataModule: batches in the layout of docs/geometry.md, with a tokenisation hook for the VLM.

Batch (dict): ``rgb`` uint8 (B, V, 3, H, W); ``depth`` float32 (B, V, H, W) (0 = invalid); ``intrinsics``
(B, V, 3, 3); ``cam_to_agent`` (B, V, 4, 4); ``target_xy`` (B, 2); ``region_mask`` and ``traversable`` bool
(B, G, G); ``occluded`` bool (B,); ``index`` int64 (B,), the sample's position in its split (results gathered
from several processes are put back in order by it, and padding duplicates dropped); ``observation`` int64 (B,),
equal for the samples of one observation (the same views, depth and rig: the model encodes them once), present
when the samples carry their ``observation_id``; ``invalid_depth`` (int, the
depth values :func:`beacon.data.validate.check_batch` zeroed); ``input_ids`` /
``attention_mask`` from the tokeniser when one is given; lists of str ``instruction``, ``stage1_answer``,
``sample_id``, ``scene_id``, ``family``, ``relation``; ``occlusion_cause`` (str, or None when a sample has none);
``counterfactual`` a list of dicts (``instruction``, ``target_xy``, …: the same observation asked about another
object) or None; ``corrupted`` a list of dicts (``instruction`` with the referring words replaced by an absent
colour and category, ``reference``) or None;
``alternatives`` a list of (K, 2) agent-frame targets the relation gives for each referable object, or None.
``referred_xy`` a list of (R, 2) agent-frame footprint centres of the objects a landmark instruction names (R = 1,
or 2 for "between"); [] for the other families, None in datasets older than generator ``procedural-5``.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.utilities import rank_zero_only
from torch.utils.data import DataLoader

from beacon.data.sampler import ResumableShuffle
from beacon.data.store import MANIFEST, DatasetError, open_split, read_manifest
from beacon.data.validate import check_batch

TENSOR_KEYS = ("depth", "intrinsics", "cam_to_agent", "target_xy", "region_mask", "traversable")
TEXT_KEYS = ("instruction", "stage1_answer", "sample_id", "scene_id", "family", "relation")
Tokenize = Callable[[list[str]], dict[str, torch.Tensor]]


def collate(samples: list[dict[str, Any]], tokenize: Tokenize | None = None) -> dict[str, Any]:
    """Stack samples from :func:`beacon.data.open_split` into one batch (see the module docstring)."""
    batch: dict[str, Any] = {
        "rgb": torch.from_numpy(np.stack([s["rgb"] for s in samples])).permute(0, 1, 4, 2, 3).contiguous(),
        "occluded": torch.tensor([s["occluded"] for s in samples], dtype=torch.bool),
        "index": torch.tensor([s["index"] for s in samples], dtype=torch.int64),
    }
    if all("observation_id" in s for s in samples):
        labels: dict[str, int] = {}
        batch["observation"] = torch.tensor(
            [labels.setdefault(s["observation_id"], len(labels)) for s in samples], dtype=torch.int64
        )
    for key in TENSOR_KEYS:
        batch[key] = torch.from_numpy(np.stack([s[key] for s in samples]))
    for key in TEXT_KEYS:
        batch[key] = [s[key] for s in samples]
    for key in ("occlusion_cause", "counterfactual", "corrupted", "alternatives", "referred_xy"):
        batch[key] = [s.get(key) for s in samples]
    batch = check_batch(batch)
    if tokenize is not None:
        batch.update(tokenize(batch["instruction"]))
    return batch


def _setup(config: Any) -> dict[str, float]:
    """What a model is built for, from a ``data`` config or a manifest's config: views, image size, grid."""
    return {
        "num_views": int(config["num_views"]),
        "image_size": int(config["image_size"]),
        "grid.extent_m": float(config["grid"]["extent_m"]),
        "grid.cell_m": float(config["grid"]["cell_m"]),
    }


def _wait_for(manifest: Path, timeout_s: float = 3600.0, poll_s: float = 5.0) -> None:
    """Block until rank 0 has written ``manifest`` (the build's last, atomic step), or fail after ``timeout_s``."""
    print(f"beacon: rank {rank_zero_only.rank} waiting for rank 0 to build {manifest.parent}")
    deadline = time.monotonic() + timeout_s
    while not manifest.is_file():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{manifest} did not appear within {timeout_s:.0f} s; build the dataset first")
        time.sleep(poll_s)


class BeaconDataModule(L.LightningDataModule):
    """Train and val loaders over a built dataset; builds the dataset first when it is missing (and says so).

    ``build_config`` is the ``data`` config to build from (required when ``build_if_missing`` may trigger);
    ``tokenize`` maps a list of instructions to ``input_ids`` / ``attention_mask`` tensors. The train loader
    shuffles with :class:`~beacon.data.sampler.ResumableShuffle` (``seed``, ``observation_group`` instructions of an
    observation kept together; sharded across DDP ranks itself, so Lightning's ``use_distributed_sampler`` stays
    off).
    """

    def __init__(
        self,
        root: str,
        batch_size: int = 16,
        num_workers: int = 1,
        build_if_missing: bool = True,
        build_config: Any = None,
        tokenize: Tokenize | None = None,
        seed: int = 0,
        observation_group: int = 1,
    ) -> None:
        super().__init__()
        self.seed = seed
        self.observation_group = observation_group
        self.train_sampler: ResumableShuffle | None = None
        self.root = Path(root)
        self.batch_size = batch_size
        self.num_workers = num_workers
        self.build_if_missing = build_if_missing
        self.build_config = build_config
        self.tokenize = tokenize
        self.splits: dict[str, Any] = {}

    def prepare_data(self) -> None:
        """Build the dataset when it is missing — on global rank 0 only; other ranks wait for its manifest."""
        if (self.root / MANIFEST).is_file():
            return
        if rank_zero_only.rank != 0:
            _wait_for(self.root / MANIFEST)
            return
        if not self.build_if_missing or self.build_config is None:
            raise FileNotFoundError(f"no dataset at {self.root}; build it with `python -m beacon.data.build`")
        print(f"beacon: no dataset at {self.root} — building it now (python -m beacon.data.build)")
        from beacon.data.builder import build

        build(self.build_config)

    def check_matches(self, data_config: Any) -> None:
        """Refuse a dataset built with other views, image size or grid than ``data_config`` (what the model is
        configured for), naming each difference — before any training starts; warn when an older generator
        version made it."""
        manifest = read_manifest(self.root)
        built = manifest["config"]
        from beacon.data.builder import GENERATOR_VERSION

        if manifest.get("generator_version") != GENERATOR_VERSION:
            warnings.warn(
                f"the dataset at {self.root} was made by generator {manifest.get('generator_version')}, this code "
                f"makes {GENERATOR_VERSION}: results are not comparable with fresh builds; rebuild it with "
                "`python -m beacon.data.build data.overwrite=true`",
                stacklevel=2,
            )
        wanted, found = _setup(data_config), _setup(built)
        differences = [
            f"{key}: dataset {found[key]}, config {wanted[key]}" for key in wanted if found[key] != wanted[key]
        ]
        if differences:
            raise DatasetError(
                f"the dataset at {self.root} was built for another setup ({'; '.join(differences)}); "
                "point data.root at a dataset built with this config, or build one (python -m beacon.data.build)"
            )

    def setup(self, stage: str | None = None) -> None:
        for split in ("train", "val"):
            if split not in self.splits:
                self.splits[split] = open_split(self.root, split)
        if self.train_sampler is None:
            train = self.splits["train"]
            self.train_sampler = ResumableShuffle(
                len(train), self.seed, self.observation_group, train.observation_starts
            )

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        return DataLoader(
            self.splits[split],
            batch_size=self.batch_size,
            sampler=self.train_sampler if shuffle else None,
            num_workers=self.num_workers,
            collate_fn=partial(collate, tokenize=self.tokenize),
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

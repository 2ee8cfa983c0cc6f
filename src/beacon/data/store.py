"""The dataset store: litdata chunks per split, and a manifest with counts, config and per-chunk checksums.

Layout of a dataset root::

    manifest.json          generator version, config and its hash, seeds, counts, per-chunk sha256, observations
    train/index.json       litdata's index (chunk list and data format)
    train/chunk-*.bin      litdata chunks: one item per observation (four views + its instruction records)
    val/...

One item holds an observation once, with every instruction record that refers to it (a JSON string) and their
region masks; :func:`open_split` flattens them to one sample per instruction. Depth is stored as uint16
millimetres (0 = invalid) and decoded to float32 metres. Only litdata's numeric and string formats are
accepted on read — a split whose index declares any other format (pickle, say) is refused before any chunk is
opened, and every chunk is checked against its manifest checksum the first time it is read.
"""

from __future__ import annotations

import bisect
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

MANIFEST = "manifest.json"
SCHEMA_VERSION = 1
SAFE_FORMATS = ("str", "int", "float", "bool", "numpy", "no_header_numpy")


class DatasetError(RuntimeError):
    """A dataset that is missing, incomplete, corrupted or unsafe to read."""


def sha256_file(path: Path, block: int = 1 << 22) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while chunk := handle.read(block):
            digest.update(chunk)
    return digest.hexdigest()


def read_manifest(root: str | Path) -> dict[str, Any]:
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise DatasetError(f"no dataset at {root}: {MANIFEST} is missing (build it with `python -m beacon.data.build`)")
    return json.loads(path.read_text())


#: Per-split manifest fields that describe the build rather than the data, left out of the fingerprint: the
#: build's timing, and the checksum of litdata's index.json, which records when it was written (``updated_at``).
BUILD_ONLY_FIELDS = ("build_seconds", "index_sha256")


def manifest_fingerprint(root: str | Path) -> str | None:
    """16 hex digits naming a built dataset's content (None without a manifest): the hash of its manifest — config,
    generator version, every record — without :data:`BUILD_ONLY_FIELDS`, so two builds of the same config (the
    build is deterministic) get the same fingerprint and any change of content another. A manifest with a digest
    of every observation's item (:func:`item_digest`, builds since 2026-12-21) is hashed with its observations in
    id order and without the chunk files, whose layout is the order the build's workers happened to finish in; an
    older one with its chunks' sha256, as it was written."""
    if not (Path(root) / MANIFEST).is_file():
        return None
    manifest = read_manifest(root)
    for info in manifest.get("splits", {}).values():
        for field in BUILD_ONLY_FIELDS:
            info.pop(field, None)
        observations = info.get("observations", [])
        if observations and all("sha256" in o for o in observations):
            info.pop("chunks", None)
            info["observations"] = sorted(observations, key=lambda o: o["observation_id"])
    return hashlib.sha256(json.dumps(manifest, sort_keys=True).encode()).hexdigest()[:16]


def item_digest(item: dict[str, Any]) -> str:
    """sha256 of a stored item as read back: each field's name, then an array's dtype, shape and bytes or another
    value's repr, in name order — what a sample holds, wherever a build stored it."""
    digest = hashlib.sha256()
    for name in sorted(item):
        value = item[name]
        digest.update(name.encode())
        if isinstance(value, np.ndarray):
            digest.update(f"{value.dtype}{value.shape}".encode())
            digest.update(np.ascontiguousarray(value).tobytes())
        else:
            digest.update(repr(value).encode())
    return digest.hexdigest()


def encode_item(observation_id: str, scene_id: str, constructed, rejected: dict[str, int]) -> dict[str, Any]:
    """One store item from a :class:`beacon.data.construction.ConstructedObservation`."""
    obs = constructed.observation
    depth_mm = np.clip(np.round(np.nan_to_num(obs.depth, nan=0.0, posinf=0.0) * 1000.0), 0, 65535).astype(np.uint16)
    meta = {
        "records": constructed.records,
        "rejected": rejected,
        "pedestrians_xy": constructed.pedestrians_xy,
        "invalid_depth": constructed.invalid_depth,
    }
    return {
        "observation_id": observation_id,
        "scene_id": scene_id,
        "rgb": np.ascontiguousarray(obs.rgb, dtype=np.uint8),
        "depth_mm": depth_mm,
        "category": constructed.categories,
        "intrinsics": obs.intrinsics.astype(np.float32),
        "cam_to_agent": obs.cam_to_agent.astype(np.float32),
        "traversable": constructed.traversable.astype(np.uint8),
        "region_masks": np.stack(constructed.region_masks).astype(np.uint8),
        "meta": json.dumps(meta),
    }


def _read_index(split_dir: Path) -> int:
    """Check litdata's index of a split (safe formats only) and return its total item count."""
    index = split_dir / "index.json"
    if not index.is_file():
        raise DatasetError(f"{index} is missing: the split was not built completely")
    content = json.loads(index.read_text())
    formats = content["config"]["data_format"]
    unsafe = [f for f in formats if f.split(":")[0] not in SAFE_FORMATS]
    if unsafe:
        raise DatasetError(f"{index} declares data formats {unsafe}; beacon reads only {SAFE_FORMATS} (no pickle)")
    return sum(int(chunk["chunk_size"]) for chunk in content["chunks"])


class SplitDataset(Sequence):
    """Random access to the flat samples (one per instruction) of a built split; values are numpy arrays."""

    def __init__(self, root: str | Path, split: str) -> None:
        from litdata import StreamingDataset

        self.root = Path(root)
        self.split = split
        manifest = read_manifest(self.root)
        if split not in manifest["splits"]:
            raise DatasetError(f"split {split!r} is not in {self.root}; available: {sorted(manifest['splits'])}")
        self.info = manifest["splits"][split]
        self.grid = manifest["config"]["grid"]
        split_dir = self.root / split
        items = _read_index(split_dir)
        # Random access by global item index. len() of a StreamingDataset is only this rank's share under DDP, so
        # the count comes from the index: sharding is the sampler's job, and every rank sees the whole split.
        self._items = StreamingDataset(str(split_dir))
        observations = self.info["observations"]
        if len(observations) != items:
            raise DatasetError(f"{split_dir}: the manifest lists {len(observations)} observations, the index {items}")
        # The build's workers finish in no fixed order, so two builds of one config store the observations in
        # different orders; samples are numbered in observation-id order, so that one seed draws the same batches
        # from any build. _stored[k] is the stored position of the k-th observation in that order.
        self._stored = sorted(range(len(observations)), key=lambda k: observations[k]["observation_id"])
        counts = [observations[k]["records"] for k in self._stored]
        self._starts = np.concatenate([[0], np.cumsum(counts)]).tolist()
        chunk_sizes = [c["items"] for c in self.info["chunks"]]
        self._chunk_starts = np.concatenate([[0], np.cumsum(chunk_sizes)]).tolist()
        self._verified: set[int] = set()
        self._cached: tuple[int, dict] | None = None

    def __len__(self) -> int:
        return self._starts[-1]

    @property
    def observation_starts(self) -> list[int]:
        """The first sample of every observation, then ``len(self)``: observation k's samples are
        ``range(starts[k], starts[k + 1])``."""
        return list(self._starts)

    def locate(self, index: int) -> tuple[int, int]:
        """Flat sample index -> (observation index, record index within it)."""
        if not 0 <= index < len(self):
            raise IndexError(f"sample {index} out of range for {len(self)} samples")
        observation = bisect.bisect_right(self._starts, index) - 1
        return observation, index - self._starts[observation]

    def observation(self, index: int) -> dict:
        """The raw item of observation ``index`` in observation-id order (decoded once and cached for consecutive
        samples)."""
        if self._cached is not None and self._cached[0] == index:
            return self._cached[1]
        stored = self._stored[index]
        self._verify_chunk(stored)
        item = dict(self._items[stored])  # litdata may hand out the same object again: never mutate it
        item["meta"] = json.loads(item["meta"])
        self._cached = (index, item)
        return item

    def _verify_chunk(self, observation: int) -> None:
        """Check the chunk holding the observation stored at position ``observation`` (once per chunk)."""
        chunk = bisect.bisect_right(self._chunk_starts, observation) - 1
        if chunk in self._verified:
            return
        entry = self.info["chunks"][chunk]
        path = self.root / self.split / entry["file"]
        if not path.is_file() or sha256_file(path) != entry["sha256"]:
            sample = self.info["observations"][observation]["observation_id"]
            raise DatasetError(
                f"corrupted or missing chunk {path} (needed for observation {sample}); "
                f"run `python -m beacon.data.verify data.root={self.root}`"
            )
        self._verified.add(chunk)

    def __getitem__(self, index: int) -> dict[str, Any]:  # type: ignore[override]
        observation, k = self.locate(int(index))
        item = self.observation(observation)
        record = item["meta"]["records"][k]
        return {
            "index": int(index),
            "observation_id": item["observation_id"],
            "rgb": item["rgb"],
            "depth": item["depth_mm"].astype(np.float32) / 1000.0,
            "intrinsics": item["intrinsics"],
            "cam_to_agent": item["cam_to_agent"],
            "instruction": record["instruction"],
            "stage1_answer": record["stage1_answer"],
            "target_xy": np.asarray(record["target_xy"], dtype=np.float32),
            "traversable": item["traversable"].astype(bool),
            "region_mask": item["region_masks"][k].astype(bool),
            "occluded": bool(record["occluded"]),
            "scene_id": item["scene_id"],
            "sample_id": f"{item['observation_id']}-{record['index_in_observation']}",
            "grid_extent_m": float(self.grid["extent_m"]),
            "grid_cell_m": float(self.grid["cell_m"]),
            "family": record["family"],
            "relation": record["relation"],
            "occlusion_cause": record["occlusion_cause"],
            "counterfactual": record["counterfactual"],
            "corrupted": record.get("corrupted"),
            "alternatives": record.get("alternatives"),
            "referred_xy": record.get("referred_xy"),
            "pedestrians_xy": np.asarray(item["meta"]["pedestrians_xy"], dtype=np.float32).reshape(-1, 2),
            "category": item.get("category"),
        }

    def records(self) -> list[dict]:
        """Every instruction record with its observation's ids, from the manifest (no chunk is read), in sample
        order."""
        observations = [self.info["observations"][k] for k in self._stored]
        return [
            dict(r, scene_id=o["scene_id"], observation_id=o["observation_id"])
            for o in observations
            for r in o["summary"]
        ]


def open_split(root: str | Path, split: str) -> SplitDataset:
    """The samples of ``split`` under ``root`` as a random-access sequence of dicts with numpy values."""
    return SplitDataset(root, split)

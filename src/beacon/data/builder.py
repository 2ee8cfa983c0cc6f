"""Building a dataset of the ``data`` config into ``data.root``: :func:`build` (``python -m beacon.data.build`` is
the command, and the DataModule calls it when the data is missing).

Each split is built by parallel workers (one procedural scene per task, a progress bar per split) into a
temporary folder beside the target, read back once to list its observations, checksummed, and then moved into
place; the manifest is written last. An interrupted build therefore never leaves a split that reads as valid,
and re-running the same command resumes by rebuilding only the splits that are not complete. Re-running with
the same config is a no-op; a different config is refused unless ``data.overwrite=true``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import multiprocessing
import os
import shutil
import sys
import time
from collections import Counter
from functools import partial
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from beacon.data.store import MANIFEST, SCHEMA_VERSION, encode_item, item_digest, sha256_file

GENERATOR_VERSION = "procedural-7"  # bump whenever generated content changes for the same config
SPLITS = ("train", "val")
_SIMULATORS: dict[str, Any] = {}
#: How the build's worker processes start: forked on Linux (the simulator and torch come imported), else the default.
START_METHOD = "fork" if sys.platform.startswith("linux") else None


#: Keys of the data config that say where a dataset goes and how fast it is built, not what it holds.
WHERE_AND_HOW_FAST = ("root", "overwrite", "num_workers", "chunk_bytes")


def data_config_dict(data: DictConfig) -> dict[str, Any]:
    """The parts of the data config that determine the content (not where it goes or how fast it is built, nor how
    it is loaded)."""
    content = OmegaConf.to_container(data, resolve=True)
    for key in (*WHERE_AND_HOW_FAST, "loader"):
        content.pop(key, None)
    content["grid"] = {"extent_m": float(data.grid.extent_m), "cell_m": float(data.grid.cell_m)}
    return content


def config_hash(content: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps({"generator": GENERATOR_VERSION, **content}, sort_keys=True).encode()).hexdigest()[
        :16
    ]


def scene_quotas(total: int, max_scenes: int, per_scene: int) -> list[int]:
    """Samples per scene: ``total`` spread over min(max_scenes, ceil(total / per_scene)) scenes, summing to total."""
    scenes = max(1, min(max_scenes, math.ceil(total / per_scene)))
    return [total // scenes + (1 if k < total % scenes else 0) for k in range(scenes)]


def _simulator(content: dict[str, Any]):
    """One simulator per worker process and config (scenes are cached inside it)."""
    key = json.dumps(content, sort_keys=True)
    if key not in _SIMULATORS:
        kind = content.get("simulator", "procedural")
        if kind == "procedural":
            _SIMULATORS[key] = _procedural(content)
        elif kind == "habitat":
            _SIMULATORS[key] = _habitat(content)
        else:
            raise ValueError(f"unknown data.simulator {kind!r}; available: procedural, habitat")
    return _SIMULATORS[key]


def _procedural(content: dict[str, Any]):
    from beacon.geometry import BEVGrid
    from beacon.sim.procedural import ProceduralSimulator
    from beacon.sim.procedural.renderer import RigSpec

    return ProceduralSimulator(
        seed=int(content["seed"]),
        scenes={"train": int(content["train_scenes"]), "val": int(content["val_scenes"])},
        rig=RigSpec(
            int(content["num_views"]),
            float(content["hfov_deg"]),
            float(content["camera_height_m"]),
            int(content["image_size"]),
        ),
        grid=BEVGrid(content["grid"]["extent_m"], content["grid"]["cell_m"]),
        observations_per_scene={"train": 10_000, "val": 10_000},  # the quotas decide when a scene is done
        instructions_per_observation=int(content["instructions_per_observation"]),
    )


def _habitat(content: dict[str, Any]):
    """The Habitat adapter (docs/habitat.md); habitat-sim is not installable in CI, so this path is untested there."""
    from beacon.sim.habitat import HabitatSimulator
    from beacon.sim.landmark_rxr import LandmarkRxR

    habitat = content["habitat"]
    reader = LandmarkRxR(habitat["landmark_rxr"], connectivity_dir=habitat["connectivity_dir"])
    return HabitatSimulator(
        habitat["scenes_dir"],
        {"train": list(habitat["train_scans"]), "val": list(habitat["val_scans"])},
        reader,
        image_size=int(content["image_size"]),
        num_views=int(content["num_views"]),
        hfov_deg=float(content["hfov_deg"]),
        camera_height_m=float(content["camera_height_m"]),
    )


def build_scene(task: tuple[str, int], content: dict[str, Any]):
    """Yield store items for one scene until its sample quota is met (the last observation may be trimmed)."""
    import torch

    from beacon.data.construction import ConstructionConfig, construct_observation
    from beacon.geometry import BEVGrid

    torch.set_num_threads(1)  # one worker process per core
    scene_id, quota = task
    sim = _simulator(content)
    config = ConstructionConfig(
        grid=BEVGrid(content["grid"]["extent_m"], content["grid"]["cell_m"]),
        region_radius_m=float(content["region_radius_m"]),
        region_source=str(content["region_source"]),
        window_image_size=int(content["window_image_size"]),
    )
    produced = 0
    for k, group in enumerate(sim.episodes(scene_id)):
        if produced >= quota:
            break
        constructed, rejected = construct_observation(sim, group, config)
        if constructed is None:
            continue
        keep = quota - produced
        constructed.records = constructed.records[:keep]
        constructed.region_masks = constructed.region_masks[:keep]
        produced += len(constructed.records)
        yield encode_item(f"{scene_id}-{k:03d}", scene_id, constructed, dict(rejected))


def _summary(record: dict) -> dict:
    keys = ("instruction", "family", "relation", "template_id", "occluded", "occlusion_cause", "distance_m", "referred")
    return {
        **{k: record[k] for k in keys},
        "index_in_observation": record["index_in_observation"],
        "has_counterfactual": record["counterfactual"] is not None,
    }


def _read_back(split_dir: str, start: int, stop: int) -> tuple[list[dict], Counter, int, int]:
    """Items ``start:stop`` of a freshly built split, read back: each observation's entry (with the digest of its
    item), and over them the rejection counts, the observations with pedestrians and the invalid depth values."""
    from litdata import StreamingDataset

    observations, rejected, pedestrians, invalid_depth = [], Counter(), 0, 0
    dataset = StreamingDataset(split_dir)
    for i in range(start, stop):
        item = dataset[i]
        meta = json.loads(item["meta"])
        rejected.update(meta["rejected"])
        pedestrians += len(meta["pedestrians_xy"]) > 0
        invalid_depth += int(meta.get("invalid_depth", 0))
        observations.append(
            {
                "observation_id": item["observation_id"],
                "scene_id": item["scene_id"],
                "sha256": item_digest(item),
                "records": len(meta["records"]),
                "pedestrians_visible": len(meta["pedestrians_xy"]),
                "summary": [_summary(r) for r in meta["records"]],
            }
        )
    return observations, rejected, pedestrians, invalid_depth


def _describe(split_dir: Path, workers: int = 1) -> dict[str, Any]:
    """Read a freshly built split back: its observations in index order and its chunks with checksums, the items
    and chunk files shared out among ``workers`` processes."""
    index = json.loads((split_dir / "index.json").read_text())
    files = [split_dir / c["filename"] for c in index["chunks"]]
    total = sum(c["chunk_size"] for c in index["chunks"])  # not len(StreamingDataset): under DDP one rank's share
    pieces = max(1, min(total, 2 * workers))  # ranges of items, a few per worker so that they finish together
    bounds = [total * k // pieces for k in range(pieces + 1)]
    ranges = [(str(split_dir), a, b) for a, b in itertools.pairwise(bounds)]
    if workers > 1:
        with multiprocessing.get_context(START_METHOD).Pool(workers) as pool:
            hashes = pool.map_async(sha256_file, files)
            parts = pool.starmap(_read_back, ranges)
            digests = hashes.get()
    else:
        digests, parts = [sha256_file(f) for f in files], [_read_back(*r) for r in ranges]
    chunks = [
        {"file": c["filename"], "items": c["chunk_size"], "bytes": c["chunk_bytes"], "sha256": digest}
        for c, digest in zip(index["chunks"], digests, strict=True)
    ]
    observations = [o for part in parts for o in part[0]]
    return {
        "observations": observations,
        "samples": sum(o["records"] for o in observations),
        "scenes": sorted({o["scene_id"] for o in observations}),
        "chunks": chunks,
        "index_sha256": sha256_file(split_dir / "index.json"),
        "rejected": dict(sum((part[1] for part in parts), Counter())),
        "observations_with_pedestrians": sum(part[2] for part in parts),
        "invalid_depth_values": sum(part[3] for part in parts),
    }


def _write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    temporary = root / f".{MANIFEST}.{os.getpid()}"
    temporary.write_text(json.dumps(manifest, indent=1))
    os.replace(temporary, root / MANIFEST)


def build(data: DictConfig) -> dict[str, Any]:
    """Build (or resume, or confirm) the dataset described by the ``data`` config; returns the manifest."""
    from litdata import optimize

    root = Path(str(data.root))
    root.mkdir(parents=True, exist_ok=True)
    content = data_config_dict(data)
    digest = config_hash(content)
    manifest_path = root / MANIFEST
    manifest: dict[str, Any] = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    if manifest and manifest.get("config_hash") != digest:
        if not data.overwrite:
            raise SystemExit(
                f"{root} holds a dataset built with another config (hash {manifest.get('config_hash')}, now {digest}). "
                "Choose another data.root, or pass data.overwrite=true to replace it."
            )
        print(f"replacing the dataset at {root} (data.overwrite=true)")
        for split in SPLITS:
            shutil.rmtree(root / split, ignore_errors=True)
        manifest = {}
    if not manifest:
        manifest = {
            "schema_version": SCHEMA_VERSION,
            "generator_version": GENERATOR_VERSION,
            "config": content,
            "config_hash": digest,
            "seed": content["seed"],
            "splits": {},
        }
    for stale in root.glob(".building-*"):
        shutil.rmtree(stale, ignore_errors=True)

    sizes = {"train": int(data.train_size), "val": int(data.val_size)}
    scene_limits = {"train": int(data.train_scenes), "val": int(data.val_scenes)}
    sim = _simulator(content)
    for split in SPLITS:
        if split in manifest["splits"] and (root / split / "index.json").is_file():
            print(f"{split}: up to date ({manifest['splits'][split]['samples']} samples)")
            continue
        shutil.rmtree(root / split, ignore_errors=True)
        quotas = scene_quotas(sizes[split], scene_limits[split], int(data.samples_per_scene))
        tasks = list(zip(sim.scene_ids(split)[: len(quotas)], quotas, strict=True))
        staging = root / f".building-{split}-{os.getpid()}"
        started = time.perf_counter()
        print(f"{split}: building {sizes[split]} samples from {len(tasks)} scenes with {data.num_workers} workers")
        optimize(
            fn=partial(build_scene, content=content),
            inputs=tasks,
            output_dir=str(staging),
            chunk_bytes=str(data.chunk_bytes),
            num_workers=int(data.num_workers),
            verbose=True,
            start_method=START_METHOD,
        )
        info = _describe(staging, int(data.num_workers))
        info["build_seconds"] = round(time.perf_counter() - started, 1)
        os.replace(staging, root / split)
        manifest["splits"][split] = info
        _write_manifest(root, manifest)
        print(
            f"{split}: {info['samples']} samples in {len(info['observations'])} observations, {info['build_seconds']} s"
        )
    return manifest

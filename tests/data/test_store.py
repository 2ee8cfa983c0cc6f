"""Building, reading, verifying and refusing datasets."""

from __future__ import annotations

import hashlib
import json
import shutil
import sys

import numpy as np
import pytest

from beacon.data import DatasetError, open_split
from beacon.data.builder import scene_quotas
from beacon.data.construction import CATEGORY_NAMES
from beacon.data.store import manifest_fingerprint, read_manifest
from beacon.data.verify import verify
from beacon.geometry import BEVGrid
from tests import processes
from tests.data.conftest import build_tiny
from tests.geometry.test_geodesic import naive_dijkstra


def test_exact_sizes_and_disjoint_scenes(tiny_dataset) -> None:
    manifest = read_manifest(tiny_dataset)
    assert manifest["splits"]["train"]["samples"] == 72 and manifest["splits"]["val"]["samples"] == 24
    assert len(open_split(tiny_dataset, "train")) == 72
    train, val = set(manifest["splits"]["train"]["scenes"]), set(manifest["splits"]["val"]["scenes"])
    assert train and val and not train & val


def test_every_rank_of_a_distributed_job_sees_the_whole_split(tiny_dataset, monkeypatch) -> None:
    alone = open_split(tiny_dataset, "train")
    monkeypatch.setenv("WORLD_SIZE", "2")  # what a DDP child process has (litdata would shard by it)
    monkeypatch.setenv("GLOBAL_RANK", "1")
    shared = open_split(tiny_dataset, "train")
    assert len(shared) == len(alone) == 72
    assert [shared[i]["sample_id"] for i in (0, 40, 71)] == [alone[i]["sample_id"] for i in (0, 40, 71)]


def test_sample_schema(tiny_dataset) -> None:
    dataset = open_split(tiny_dataset, "val")
    sample = dataset[len(dataset) - 1]
    g = BEVGrid(sample["grid_extent_m"], sample["grid_cell_m"]).size
    expected = {
        "rgb": ((4, 112, 112, 3), np.uint8),
        "depth": ((4, 112, 112), np.float32),
        "intrinsics": ((4, 3, 3), np.float32),
        "cam_to_agent": ((4, 4, 4), np.float32),
        "target_xy": ((2,), np.float32),
        "traversable": ((g, g), np.bool_),
        "region_mask": ((g, g), np.bool_),
        "category": ((4, 112, 112), np.uint8),
    }
    for key, (shape, dtype) in expected.items():
        assert sample[key].shape == shape and sample[key].dtype == dtype, key
    assert isinstance(sample["instruction"], str) and sample["stage1_answer"].startswith("Move towards the ")
    assert isinstance(sample["occluded"], bool) and sample["sample_id"] and sample["scene_id"].startswith("val-")
    assert (sample["depth"] >= 0).all() and sample["depth"].max() > 0.5
    assert sample["category"].max() <= len(CATEGORY_NAMES) and (sample["depth"][sample["category"] > 0] > 0).all()
    assert any(dataset[k]["category"].any() for k in range(len(dataset)))
    with pytest.raises(IndexError):
        dataset[len(dataset)]


def test_sample_ids_are_unique_and_records_follow_their_observation(tiny_dataset) -> None:
    dataset = open_split(tiny_dataset, "train")
    ids = [dataset[i]["sample_id"] for i in range(len(dataset))]
    assert len(set(ids)) == len(ids)
    first, second = dataset.locate(0), dataset.locate(1)
    assert first[0] == second[0] or second == (first[0] + 1, 0)


def test_regions_are_geodesic_balls_on_the_oracle_map(tiny_oracle_dataset) -> None:
    dataset = open_split(tiny_oracle_dataset, "train")
    checked = 0
    for index in range(0, len(dataset), 5):
        sample = dataset[index]
        grid = BEVGrid(sample["grid_extent_m"], sample["grid_cell_m"])
        x, y = (float(v) for v in sample["target_xy"])
        i, j = int(np.ceil((grid.extent_m - x) / grid.cell_m) - 1), int(np.ceil((grid.extent_m - y) / grid.cell_m) - 1)
        if not sample["traversable"][i, j]:
            continue  # snapped targets are covered by the construction tests
        expected = naive_dijkstra(sample["traversable"], (i, j), grid.cell_m) <= 1.0 + 1e-6
        assert np.array_equal(sample["region_mask"], expected), sample["sample_id"]
        checked += 1
    assert checked >= 5


def test_estimated_regions_mostly_lie_on_oracle_free_space(tiny_dataset) -> None:
    dataset = open_split(tiny_dataset, "train")
    inside = [dataset[i]["traversable"][dataset[i]["region_mask"]].mean() for i in range(len(dataset))]
    assert np.mean(inside) > 0.85


def test_occlusion_flags_against_independent_line_of_sight(tiny_dataset) -> None:
    """Re-derive visibility by segment casting from each camera to the floor target through the scene's boxes and
    (moving) pedestrians — no rendering, no depth — and compare with the stored depth-consistency flags."""
    from beacon.sim.procedural.simulator import ProceduralSimulator

    manifest = read_manifest(tiny_dataset)
    sim = ProceduralSimulator(seed=manifest["config"]["seed"])
    dataset = open_split(tiny_dataset, "train")
    agree, total = 0, 0
    for index in range(len(dataset)):
        sample = dataset[index]
        visible = _line_of_sight_visible(sim, sample, sample["sample_id"].rsplit("-", 1)[0])
        if visible is None:
            continue
        agree += visible != sample["occluded"]
        total += 1
    assert total >= 40 and agree / total >= 0.9, f"{agree}/{total} agree"


def _line_of_sight_visible(sim, sample, observation_id) -> bool | None:
    """True if some camera in whose field of view the target lies sees it along an unobstructed segment."""
    scene = sim.scene(sample["scene_id"])
    # The sample is agent-frame; the start pose comes from regenerating the scene's episodes.
    pose, timestep = _start_of(sim, sample["scene_id"], observation_id)
    if pose is None:
        return None
    target = pose.agent_to_world(np.asarray(sample["target_xy"], dtype=np.float64))
    target3 = np.array([target[0], target[1], 0.02])
    boxes_lo, boxes_hi = scene.static.box_min, scene.static.box_max
    cyl = scene.pedestrian_primitives(timestep)
    centres = np.concatenate([scene.static.cyl_center, cyl[0]])
    radii = np.concatenate([scene.static.cyl_radius, cyl[1]])
    tops = np.concatenate([scene.static.cyl_z[:, 1], cyl[2][:, 1]])
    for view in range(4):
        cam = sample["cam_to_agent"][view].astype(np.float64)
        k = sample["intrinsics"][view].astype(np.float64)
        local = np.linalg.inv(cam) @ np.array([*sample["target_xy"], 0.0, 1.0])
        if local[2] <= 0:
            continue
        u, v = k[0, 0] * local[0] / local[2] + k[0, 2], k[1, 1] * local[1] / local[2] + k[1, 2]
        if not (0 <= u < 112 and 0 <= v < 112):
            continue
        origin = np.array([pose.x, pose.y, cam[2, 3]])
        segment = target3 - origin
        blocked = False
        for lo, hi in zip(boxes_lo, boxes_hi, strict=True):
            with np.errstate(divide="ignore", invalid="ignore"):
                t0, t1 = (lo - origin) / segment, (hi - origin) / segment
            near, far = np.nanmax(np.minimum(t0, t1)), np.nanmin(np.maximum(t0, t1))
            if near <= far and 0 < near < 0.97:
                blocked = True
                break
        for c, r, top in zip(centres, radii, tops, strict=True):
            ts = np.linspace(0, 0.97, 200)
            points = origin + ts[:, None] * segment
            if ((np.linalg.norm(points[:, :2] - c, axis=1) < r) & (points[:, 2] < top)).any():
                blocked = True
                break
        if not blocked:
            return True
    return False


_STARTS: dict[str, list] = {}


def _start_of(sim, scene_id, observation_id):
    if scene_id not in _STARTS:
        _STARTS[scene_id] = [(g[0].start, g[0].timestep) for g in sim.episodes(scene_id)]
    wanted = int(observation_id.rsplit("-", 1)[1])
    starts = _STARTS[scene_id]
    return starts[wanted] if wanted < len(starts) else (None, None)


def test_scene_quotas_sum_exactly() -> None:
    assert scene_quotas(72, 200, 30) == [24, 24, 24]
    assert sum(scene_quotas(12000, 200, 30)) == 12000 and len(scene_quotas(12000, 200, 30)) == 200
    assert scene_quotas(5, 40, 30) == [5]


def test_rebuild_is_a_no_op_and_another_config_is_refused(tmp_path) -> None:
    root = build_tiny(tmp_path / "d")
    before = (root / "manifest.json").stat().st_mtime_ns
    build_tiny(root)
    assert (root / "manifest.json").stat().st_mtime_ns == before
    with pytest.raises(SystemExit, match="another config"):
        build_tiny(root, "data.seed=1")


def test_interrupted_build_resumes_and_leaves_nothing_half_valid(tmp_path) -> None:
    root = build_tiny(tmp_path / "d")
    manifest = json.loads((root / "manifest.json").read_text())
    # Simulate a crash during val: val's folder half-written, no manifest entry, a staging folder left behind.
    del manifest["splits"]["val"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    (root / "val" / "index.json").unlink()
    (root / ".building-val-123").mkdir()
    (root / ".building-val-123" / "chunk-0-0.bin").write_bytes(b"partial")
    with pytest.raises(DatasetError, match="split 'val' is not in"):
        open_split(root, "val")
    build_tiny(root)
    assert not list(root.glob(".building-*"))
    assert len(open_split(root, "val")) == 24 and verify(root) == []


def test_verify_names_corrupted_and_missing_chunks(tmp_path, tiny_dataset) -> None:
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    assert verify(root) == []
    chunk = sorted((root / "train").glob("chunk-*.bin"))[0]
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0xFF
    chunk.write_bytes(bytes(data))
    missing = sorted((root / "val").glob("chunk-*.bin"))[0]
    missing.unlink()
    problems = verify(root)
    assert any(str(chunk) in p and p.startswith("corrupted") for p in problems)
    assert any(str(missing) in p and p.startswith("missing") for p in problems)
    result = processes.run([sys.executable, "-m", "beacon.data.verify", f"data.root={root}"])
    assert result.returncode == 1 and str(chunk) in result.stdout
    # Reading a sample from the corrupted chunk fails with the file and the observation named.
    dataset = open_split(root, "train")
    with pytest.raises(DatasetError, match=r"corrupted or missing chunk .*chunk-"):
        for index in range(len(dataset)):
            dataset[index]


def test_a_split_declaring_pickle_is_refused(tmp_path, tiny_dataset) -> None:
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    index_path = root / "train" / "index.json"
    index = json.loads(index_path.read_text())
    index["config"]["data_format"][-1] = "pickle"
    index_path.write_text(json.dumps(index))
    with pytest.raises(DatasetError, match="no pickle"):
        open_split(root, "train")


def test_two_builds_of_one_config_share_a_fingerprint_that_any_content_change_breaks(tmp_path, tiny_dataset) -> None:
    # One worker stores the scenes in order; the default two (tiny_dataset) store them in the order the workers
    # happen to finish in, so their chunk files differ, not their items.
    first = build_tiny(tmp_path / "first", "data.num_workers=1")
    again = build_tiny(tmp_path / "again", "data.num_workers=1")
    chunks = {
        root: [c["sha256"] for c in read_manifest(root)["splits"]["train"]["chunks"]] for root in (first, tiny_dataset)
    }
    assert chunks[first] != chunks[tiny_dataset]
    assert manifest_fingerprint(again) == manifest_fingerprint(first) == manifest_fingerprint(tiny_dataset) is not None
    manifest = json.loads((again / "manifest.json").read_text())
    manifest["splits"]["val"]["build_seconds"] = 12345.0  # the build's timing is not content
    (again / "manifest.json").write_text(json.dumps(manifest))
    assert manifest_fingerprint(again) == manifest_fingerprint(first)
    manifest["splits"]["val"]["observations"][0]["sha256"] = "0" * 64  # one item's content
    (again / "manifest.json").write_text(json.dumps(manifest))
    assert manifest_fingerprint(again) != manifest_fingerprint(first)
    assert manifest_fingerprint(tmp_path / "nothing") is None


def test_a_manifest_without_item_digests_keeps_its_fingerprint_of_the_chunks(tmp_path, tiny_dataset) -> None:
    # Builds before the item digests: their fingerprint, quoted in runs' provenance, is still the one computed then.
    manifest = json.loads((tiny_dataset / "manifest.json").read_text())
    for info in manifest["splits"].values():
        for observation in info["observations"]:
            del observation["sha256"]
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    for info in manifest["splits"].values():
        for field in ("build_seconds", "index_sha256"):
            info.pop(field, None)
    then = hashlib.sha256(json.dumps(manifest, sort_keys=True).encode()).hexdigest()[:16]
    assert manifest_fingerprint(tmp_path) == then
    manifest["splits"]["train"]["chunks"][0]["sha256"] = "0" * 64
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert manifest_fingerprint(tmp_path) != then


def test_samples_are_numbered_in_observation_order_whatever_order_the_build_stored_them(
    tmp_path, tiny_dataset, monkeypatch
) -> None:
    # One build worker stores the scenes in the order it is given them: once as the build lists them, once
    # reversed. (The default two workers interleave them as they happen to finish: tiny_dataset, any order.)
    import litdata

    single = build_tiny(tmp_path / "single", "data.num_workers=1")
    optimize = litdata.optimize
    monkeypatch.setattr(litdata, "optimize", lambda inputs, **kwargs: optimize(inputs=inputs[::-1], **kwargs))
    reversed_ = build_tiny(tmp_path / "reversed", "data.num_workers=1")
    stored = [
        [o["observation_id"] for o in read_manifest(root)["splits"]["train"]["observations"]]
        for root in (single, reversed_, tiny_dataset)
    ]
    assert stored[0] != stored[1] and sorted(stored[0]) == sorted(stored[1]) == sorted(stored[2])
    for other in (reversed_, tiny_dataset):
        _same_samples_in_observation_order(open_split(single, "train"), open_split(other, "train"))


def _same_samples_in_observation_order(a, b) -> None:
    assert len(a) == len(b)
    ids = []
    for index in range(len(a)):
        x, y = a[index], b[index]
        assert x["sample_id"] == y["sample_id"] and x["instruction"] == y["instruction"]
        assert np.array_equal(x["rgb"], y["rgb"]) and np.array_equal(x["target_xy"], y["target_xy"])
        ids.append(x["sample_id"])
    assert ids == sorted(ids, key=lambda s: (s.rsplit("-", 1)[0], int(s.rsplit("-", 1)[1])))
    # records() lists the same samples in the same order, without reading a chunk
    assert [f"{r['observation_id']}-{r['index_in_observation']}" for r in b.records()] == ids


@pytest.mark.parametrize("workers", [1, 2, 5])
def test_a_split_read_back_by_several_processes_is_described_as_the_build_wrote_it(tiny_dataset, workers) -> None:
    from pathlib import Path

    from litdata import StreamingDataset

    from beacon.data.builder import _describe
    from beacon.data.store import item_digest

    split = Path(tiny_dataset) / "train"
    described = _describe(split, workers)
    # Independently: every stored item read in index order, every chunk file hashed whole.
    index = json.loads((split / "index.json").read_text())
    dataset = StreamingDataset(str(split))
    items = [dataset[i] for i in range(sum(c["chunk_size"] for c in index["chunks"]))]
    assert [(o["observation_id"], o["sha256"]) for o in described["observations"]] == [
        (item["observation_id"], item_digest(item)) for item in items
    ]
    assert described["samples"] == 72 == sum(len(json.loads(item["meta"])["records"]) for item in items)
    assert [c["sha256"] for c in described["chunks"]] == [
        hashlib.sha256((split / c["filename"]).read_bytes()).hexdigest() for c in index["chunks"]
    ]
    written = dict(read_manifest(tiny_dataset)["splits"]["train"])
    written.pop("build_seconds")
    assert described == written  # what the build wrote, with its own number of processes

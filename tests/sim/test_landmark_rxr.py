"""The Landmark-RxR reader against hand-worked expectations on the small fixture.

Fixture geometry (scan0_connectivity.json, floor point = pose translation with z − height):
vpA (0, 0, 0), vpB (2, 0, 0), vpC (2, 2, 1.75 − 1.5 = 0.25), vpD (2, 5, 0), vpE (−1, 1, 0); vpX is excluded and
vpBad has a 15-float pose. landmark_rxr_small.json holds four records: 101 (canonical field names, two
sub-instructions), 102 (aliases sub_instr / sub_path, three sub-instructions, the last one through the unknown
viewpoint vpZ), 103 (two sub-instructions but one sub-path) and 104 (no scan).
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import pytest

from beacon.sim.landmark_rxr import (
    LandmarkRxR,
    LandmarkRxRError,
    group_by_start,
    load_connectivity,
    load_connectivity_dir,
    read_sub_instructions,
    to_episodes,
)
from beacon.sim.protocol import Pose

FIXTURES = Path(__file__).parent / "fixtures"
RXR = FIXTURES / "landmark_rxr_small.json"
CONNECTIVITY = FIXTURES / "scan0_connectivity.json"

POSITIONS = {
    "scan0": {
        "vpA": (0.0, 0.0, 0.0),
        "vpB": (2.0, 0.0, 0.0),
        "vpC": (2.0, 2.0, 0.25),
        "vpD": (2.0, 5.0, 0.0),
        "vpE": (-1.0, 1.0, 0.0),
    }
}
# Facing from vpB (2, 0) towards vpE (−1, 1): direction (−3, 1), in the second quadrant.
YAW_B_TO_E = math.pi - math.atan(1.0 / 3.0)


def _records() -> list[dict]:
    return json.loads(RXR.read_text())["episodes"]


def _assert_pose(actual: Pose, x: float, y: float, yaw: float) -> None:
    assert (actual.x, actual.y) == pytest.approx((x, y))
    assert actual.yaw == pytest.approx(yaw)


def _assert_fixture_episodes(reader: LandmarkRxR) -> None:
    episodes = reader.episodes("scan0")
    assert [e.instruction for e in episodes] == [
        "Walk past the sofa to the lamp.",
        "Then go through the door ahead and stop.",
        "Step forward.",
        "Turn back left to the plant.",
    ]
    assert reader.report.episodes == 4


def test_connectivity_floor_points_skip_excluded_and_malformed() -> None:
    positions = load_connectivity(CONNECTIVITY)
    assert set(positions) == {"vpA", "vpB", "vpC", "vpD", "vpE"}
    assert positions["vpC"] == pytest.approx((2.0, 2.0, 0.25))
    assert positions["vpE"] == pytest.approx((-1.0, 1.0, 0.0))


def test_connectivity_dir_loads_scans_with_a_file(tmp_path: Path) -> None:
    (tmp_path / "scan0_connectivity.json").write_text(CONNECTIVITY.read_text())
    found = load_connectivity_dir(tmp_path, ["scan0", "scan9"])
    assert list(found) == ["scan0"]
    assert found["scan0"]["vpD"] == pytest.approx((2.0, 5.0, 0.0))
    with pytest.raises(LandmarkRxRError, match="does not exist"):
        load_connectivity_dir(tmp_path / "missing", ["scan0"])


def test_record_counts_and_skip_reasons() -> None:
    subs, report = read_sub_instructions(RXR)
    assert report.records == 4
    assert report.records_read == 2
    assert dict(report.skipped_records) == {"sub-instruction / sub-path count mismatch": 1, "missing scan": 1}
    assert report.sub_instructions == 5
    assert [(s.instruction_id, s.index, s.count) for s in subs] == [
        ("101", 0, 2),
        ("101", 1, 2),
        ("102", 0, 3),
        ("102", 1, 3),
        ("102", 2, 3),
    ]
    # the alias record 102 reads its sub-paths from "sub_path"
    assert subs[3].viewpoints == ("vpB", "vpE")
    assert subs[2].path_id == "7"
    assert subs[2].language == "en-IN"


def test_episodes_from_connectivity_positions() -> None:
    reader = LandmarkRxR(RXR, connectivity_dir=FIXTURES)
    assert reader.scans() == ["scan0"]
    assert dict(reader.report.skipped_sub_instructions) == {"unknown viewpoint": 1}
    first, second, third, fourth = reader.episodes("scan0")

    # 101/0: vpA -> vpB -> vpC. Start at vpA facing vpB (+x, yaw 0); target vpC.
    assert first.scene_id == "scan0"
    _assert_pose(first.start, 0.0, 0.0, 0.0)
    assert first.target_xy == pytest.approx((2.0, 2.0))
    assert first.timestep == 0
    # window: the last three viewpoints, each facing the direction of travel into it (vpA keeps the start yaw)
    assert [t for _, t in first.window] == [0, 0, 0]
    _assert_pose(first.window[0][0], 0.0, 0.0, 0.0)
    _assert_pose(first.window[1][0], 2.0, 0.0, 0.0)
    _assert_pose(first.window[2][0], 2.0, 2.0, math.pi / 2)
    assert first.meta["start_viewpoint"] == "vpA"
    assert first.meta["target_viewpoint"] == "vpC"
    assert first.meta["viewpoints"] == ["vpA", "vpB", "vpC"]
    assert first.meta["start_z"] == pytest.approx(0.0)
    assert first.meta["target_z"] == pytest.approx(0.25)
    assert (first.meta["instruction_id"], first.meta["path_id"], first.meta["sub_index"]) == ("101", "7", 0)
    json.dumps(first.meta)  # JSON-serialisable

    # 101/1: vpC -> vpD, straight along +y.
    _assert_pose(second.start, 2.0, 2.0, math.pi / 2)
    assert second.target_xy == pytest.approx((2.0, 5.0))
    assert len(second.window) == 2
    _assert_pose(second.window[1][0], 2.0, 5.0, math.pi / 2)

    # 102/0 (alias fields): vpA -> vpB.
    _assert_pose(third.start, 0.0, 0.0, 0.0)
    assert third.target_xy == pytest.approx((2.0, 0.0))

    # 102/1: vpB -> vpE, facing (−3, 1).
    _assert_pose(fourth.start, 2.0, 0.0, YAW_B_TO_E)
    assert fourth.target_xy == pytest.approx((-1.0, 1.0))
    _assert_pose(fourth.window[1][0], -1.0, 1.0, YAW_B_TO_E)


def test_window_size_keeps_the_last_viewpoints() -> None:
    subs, _ = read_sub_instructions(RXR)
    episodes, _ = to_episodes(subs[:1], POSITIONS, window_size=2)
    (episode,) = episodes
    assert len(episode.window) == 2
    _assert_pose(episode.window[0][0], 2.0, 0.0, 0.0)
    _assert_pose(episode.window[1][0], 2.0, 2.0, math.pi / 2)
    with pytest.raises(ValueError, match="window_size"):
        to_episodes(subs, POSITIONS, window_size=0)


def test_start_faces_the_first_viewpoint_at_another_floor_position() -> None:
    # vpA2 shares vpA's floor position (e.g. a viewpoint straight above); the facing comes from vpB instead.
    positions = {"scan0": {**POSITIONS["scan0"], "vpA2": (0.0, 0.0, 3.0)}}
    subs, _ = read_sub_instructions(RXR)
    sub = subs[0]
    moved = type(sub)(sub.scan, sub.instruction_id, sub.path_id, 0, 1, sub.text, ("vpA", "vpA2", "vpE"))
    (episode,), _ = to_episodes([moved], positions)
    # vpA (0, 0) -> vpE (−1, 1): direction (−1, 1), yaw 3π/4
    _assert_pose(episode.start, 0.0, 0.0, 3 * math.pi / 4)


def test_sub_instruction_skip_reasons() -> None:
    subs, _ = read_sub_instructions(RXR)
    sub = subs[0]
    make = type(sub)
    cases = [
        make(sub.scan, "a", None, 0, 1, "", ("vpA", "vpB")),
        make("scan9", "b", None, 0, 1, "Go.", ("vpA", "vpB")),
        make(sub.scan, "c", None, 0, 1, "Go.", ("vpA",)),
        make(sub.scan, "d", None, 0, 1, "Go.", ("vpA", "vpA")),
    ]
    episodes, skipped = to_episodes(cases, POSITIONS)
    assert episodes == []
    assert dict(skipped) == {
        "empty instruction": 1,
        "unknown scan": 1,
        "sub-path shorter than 2 viewpoints": 1,
        "sub-path does not move": 1,
    }


def test_grouping_by_start_viewpoint_and_pose() -> None:
    reader = LandmarkRxR(RXR, POSITIONS)
    groups = reader.groups("scan0")
    # 101/0 and 102/0 both leave vpA towards vpB: one group; the others start elsewhere.
    assert [[(e.meta["instruction_id"], e.meta["sub_index"]) for e in g] for g in groups] == [
        [("101", 0), ("102", 0)],
        [("101", 1)],
        [("102", 1)],
    ]
    assert groups == group_by_start(reader.episodes("scan0"))
    assert reader.groups("unknown") == []


def test_same_viewpoint_facing_differently_gives_separate_groups() -> None:
    subs, _ = read_sub_instructions(RXR)
    sub = subs[0]
    make = type(sub)
    towards_b = make(sub.scan, "x", None, 0, 1, "Go east.", ("vpA", "vpB"))
    towards_e = make(sub.scan, "y", None, 0, 1, "Go north-west.", ("vpA", "vpE"))
    episodes, _ = to_episodes([towards_b, towards_e], POSITIONS)
    assert [len(g) for g in group_by_start(episodes)] == [1, 1]


def test_gzip_json_is_read_like_plain_json(tmp_path: Path) -> None:
    path = tmp_path / "landmark_rxr.json.gz"
    path.write_bytes(gzip.compress(RXR.read_bytes()))
    _assert_fixture_episodes(LandmarkRxR(path, POSITIONS))


def test_json_list_without_container(tmp_path: Path) -> None:
    path = tmp_path / "landmark_rxr.json"
    path.write_text(json.dumps(_records()))
    _assert_fixture_episodes(LandmarkRxR(path, POSITIONS))


def test_json_lines_with_bad_lines(tmp_path: Path) -> None:
    lines = [json.dumps(record) for record in _records()]
    lines[1:1] = ["{not json", '"just a string"', ""]
    for path, data in (
        (tmp_path / "landmark_rxr.jsonl", "\n".join(lines).encode()),
        (tmp_path / "landmark_rxr.jsonl.gz", gzip.compress("\n".join(lines).encode())),
    ):
        path.write_bytes(data)
        reader = LandmarkRxR(path, POSITIONS)
        _assert_fixture_episodes(reader)
        # 4 records + 2 bad lines (the blank line is not a record)
        assert reader.report.records == 6
        assert dict(reader.report.skipped_records) == {
            "invalid JSON line": 1,
            "not a JSON object": 1,
            "sub-instruction / sub-path count mismatch": 1,
            "missing scan": 1,
        }
        assert "4/5 sub-instructions made episodes" in reader.report.summary()


def test_single_line_json_lines_file(tmp_path: Path) -> None:
    path = tmp_path / "one.jsonl"
    path.write_text(json.dumps(_records()[0]) + "\n")
    subs, report = read_sub_instructions(path)
    assert report.records == 1
    assert len(subs) == 2


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("empty.json", b"", "neither JSON"),
        ("garbage.json", b"][ not json at all", "neither JSON"),
        ("object.json", b'{"meta": {"version": 1}}', "no list of records"),
        ("number.json", b"42", "not a list or object"),
        ("broken.json.gz", b"\x1f\x8b\x08\x00garbage", "cannot read"),
    ],
)
def test_unreadable_files_raise(tmp_path: Path, name: str, content: bytes, message: str) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(LandmarkRxRError, match=message):
        read_sub_instructions(path)


def test_missing_file_raises(tmp_path: Path) -> None:
    with pytest.raises(LandmarkRxRError, match="cannot read"):
        read_sub_instructions(tmp_path / "absent.json")


def test_positions_source_must_be_exactly_one() -> None:
    with pytest.raises(ValueError, match="exactly one"):
        LandmarkRxR(RXR)
    with pytest.raises(ValueError, match="exactly one"):
        LandmarkRxR(RXR, POSITIONS, connectivity_dir=FIXTURES)

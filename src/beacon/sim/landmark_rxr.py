"""A tolerant reader of Landmark-RxR sub-instructions, producing :class:`~beacon.sim.protocol.Episode` records.

RxR guide records carry ``instruction_id``, ``path_id``, ``scan``, ``path`` (viewpoint ids), ``heading``,
``instruction`` and ``timed_instruction``. Landmark-RxR splits the English guide instructions into
sub-instruction / sub-path pairs. Its field names are not officially documented, so the reader accepts aliases:
sub-instructions under the first of :data:`SUB_INSTRUCTION_KEYS`, sub-paths (lists of viewpoint ids) under the
first of :data:`SUB_PATH_KEYS`. A file is JSON (a list of records, or an object with the list under one of
:data:`RECORD_LIST_KEYS`) or JSON lines, gzip-compressed or not (detected from the content, not the name).

A malformed record is skipped and counted in :class:`ReadReport` under its reason; only an unreadable file raises
:class:`LandmarkRxRError`. Each sub-instruction becomes one episode:

- start: the sub-path's first viewpoint, **facing the next viewpoint of the sub-path** (the first later one at a
  different floor position). RxR's ``heading`` is not used: it is the heading at the start of the whole path, and
  a sub-path's start is usually mid-path, where the direction of travel is the natural facing.
- target: the sub-path's last viewpoint.
- window: poses at the sub-path's last ``window_size`` viewpoints (timestep 0), each facing the direction of
  travel into it (the segment from the previous viewpoint); the sub-path's first viewpoint keeps the start yaw.

Viewpoint ids become world positions through ``viewpoint_positions[scan][viewpoint] = (x, y, z)``: the **floor**
point under the viewpoint in the Matterport3D world frame (metres, z up), which is beacon's world frame.
:func:`load_connectivity` builds it from the standard ``<scan>_connectivity.json`` files.
"""

from __future__ import annotations

import gzip
import json
import math
import zlib
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from beacon.sim.protocol import Episode, Pose

#: Field names tried, in order, for a record's sub-instructions (list of str).
SUB_INSTRUCTION_KEYS: tuple[str, ...] = ("sub_instructions", "sub_instr", "sub_instruction")
#: Field names tried, in order, for a record's sub-paths (list of lists of viewpoint ids).
SUB_PATH_KEYS: tuple[str, ...] = ("sub_paths", "sub_path")
#: Keys under which a top-level JSON object may hold the list of records.
RECORD_LIST_KEYS: tuple[str, ...] = ("episodes", "data", "records")

#: A floor position (x, y, z) in metres, world frame (z up).
Position = tuple[float, float, float]

_GZIP_MAGIC = b"\x1f\x8b"
_MIN_STEP_M = 1e-6  # viewpoints closer than this on the floor give no facing direction


class LandmarkRxRError(ValueError):
    """The Landmark-RxR (or connectivity) file itself cannot be read or parsed."""


@dataclass(frozen=True)
class SubInstruction:
    """One sub-instruction / sub-path pair of a Landmark-RxR record."""

    scan: str
    instruction_id: str
    path_id: str | None
    index: int  # position within the record's sub-instructions
    count: int  # number of sub-instructions in the record
    text: str
    viewpoints: tuple[str, ...]
    language: str | None = None


@dataclass
class ReadReport:
    """What reading a Landmark-RxR file gave: counts, and the reasons for everything skipped."""

    source: str
    records: int = 0  # records found in the file, valid or not
    sub_instructions: int = 0  # sub-instruction / sub-path pairs in the valid records
    episodes: int = 0
    skipped_records: Counter[str] = field(default_factory=Counter)
    skipped_sub_instructions: Counter[str] = field(default_factory=Counter)

    @property
    def records_read(self) -> int:
        """Records that parsed into sub-instructions."""
        return self.records - sum(self.skipped_records.values())

    def summary(self) -> str:
        """One human-readable line."""
        parts = [
            f"{self.source}: {self.records_read}/{self.records} records, {self.episodes}/{self.sub_instructions} "
            "sub-instructions made episodes"
        ]
        for label, skipped in (("records", self.skipped_records), ("sub-instructions", self.skipped_sub_instructions)):
            if skipped:
                reasons = ", ".join(f"{reason}: {n}" for reason, n in sorted(skipped.items()))
                parts.append(f"skipped {label} ({reasons})")
        return "; ".join(parts)


class _Skip(Exception):
    """Internal: this record or sub-instruction is skipped for the given reason."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


_INVALID_LINE = object()  # stands for a JSON-lines line that does not parse


def _read_text(path: Path) -> str:
    try:
        raw = path.read_bytes()
        if raw[:2] == _GZIP_MAGIC:
            raw = gzip.decompress(raw)
        return raw.decode("utf-8-sig")
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as error:
        raise LandmarkRxRError(f"cannot read {path}: {error}") from error


def _looks_like_record(document: dict) -> bool:
    return "scan" in document or any(key in document for key in (*SUB_INSTRUCTION_KEYS, *SUB_PATH_KEYS))


def _raw_records(text: str, path: Path) -> list[object]:
    """The file's records, as parsed JSON values (:data:`_INVALID_LINE` for a JSON-lines line that fails)."""
    try:
        document = json.loads(text)
    except json.JSONDecodeError as whole_error:
        lines = [line for line in text.splitlines() if line.strip()]
        records: list[object] = []
        for line in lines:
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                records.append(_INVALID_LINE)
        if all(record is _INVALID_LINE for record in records):
            raise LandmarkRxRError(f"{path} is neither JSON ({whole_error}) nor JSON lines") from whole_error
        return records
    if isinstance(document, list):
        return document
    if isinstance(document, dict):
        for key in RECORD_LIST_KEYS:
            if isinstance(document.get(key), list):
                return document[key]
        if _looks_like_record(document):  # a one-line JSON-lines file
            return [document]
        raise LandmarkRxRError(f"{path}: a JSON object with no list of records under any of {RECORD_LIST_KEYS}")
    raise LandmarkRxRError(f"{path}: the top-level JSON value is a {type(document).__name__}, not a list or object")


def _first_present(record: dict, keys: Sequence[str]) -> object:
    for key in keys:
        if key in record:
            return record[key]
    return None


def _parse_record(record: object, position: int) -> list[SubInstruction]:
    if record is _INVALID_LINE:
        raise _Skip("invalid JSON line")
    if not isinstance(record, dict):
        raise _Skip("not a JSON object")
    scan = record.get("scan")
    if not isinstance(scan, str) or not scan:
        raise _Skip("missing scan")
    texts = _first_present(record, SUB_INSTRUCTION_KEYS)
    paths = _first_present(record, SUB_PATH_KEYS)
    if texts is None:
        raise _Skip("missing sub-instructions")
    if paths is None:
        raise _Skip("missing sub-paths")
    if not isinstance(texts, list) or not all(isinstance(text, str) for text in texts):
        raise _Skip("sub-instructions not a list of strings")
    if not isinstance(paths, list) or not all(
        isinstance(sub_path, list) and all(isinstance(v, str) for v in sub_path) for sub_path in paths
    ):
        raise _Skip("sub-paths not a list of viewpoint lists")
    if len(texts) != len(paths):
        raise _Skip("sub-instruction / sub-path count mismatch")
    if not texts:
        raise _Skip("no sub-instructions")
    raw_id = _first_present(record, ("instruction_id", "instr_id"))
    instruction_id = f"record-{position}" if raw_id is None else str(raw_id)
    path_id = None if record.get("path_id") is None else str(record["path_id"])
    language = record.get("language") if isinstance(record.get("language"), str) else None
    return [
        SubInstruction(scan, instruction_id, path_id, i, len(texts), text.strip(), tuple(sub_path), language)
        for i, (text, sub_path) in enumerate(zip(texts, paths, strict=True))
    ]


def read_sub_instructions(path: str | Path) -> tuple[list[SubInstruction], ReadReport]:
    """Every sub-instruction of a Landmark-RxR file (JSON or JSON lines, gzip or not), with the read report.

    Raises :class:`LandmarkRxRError` only when the file cannot be read or is not JSON / JSON lines at all.
    """
    path = Path(path)
    report = ReadReport(source=str(path))
    subs: list[SubInstruction] = []
    for position, record in enumerate(_raw_records(_read_text(path), path)):
        report.records += 1
        try:
            parsed = _parse_record(record, position)
        except _Skip as skip:
            report.skipped_records[skip.reason] += 1
            continue
        subs.extend(parsed)
    report.sub_instructions = len(subs)
    return subs, report


def _heading(a: Position, b: Position) -> float | None:
    """World yaw of the floor direction from ``a`` to ``b``; None when they share a floor position."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    if math.hypot(dx, dy) < _MIN_STEP_M:
        return None
    return math.atan2(dy, dx)


def _episode(sub: SubInstruction, viewpoint_positions: Mapping[str, Mapping[str, Position]], window: int) -> Episode:
    if not sub.text:
        raise _Skip("empty instruction")
    scan_positions = viewpoint_positions.get(sub.scan)
    if scan_positions is None:
        raise _Skip("unknown scan")
    if any(v not in scan_positions for v in sub.viewpoints):
        raise _Skip("unknown viewpoint")
    if len(sub.viewpoints) < 2:
        raise _Skip("sub-path shorter than 2 viewpoints")
    points = [tuple(float(c) for c in scan_positions[v]) for v in sub.viewpoints]
    start_yaw = next((h for p in points[1:] if (h := _heading(points[0], p)) is not None), None)
    if start_yaw is None:
        raise _Skip("sub-path does not move")
    poses = []
    for k in range(max(0, len(points) - window), len(points)):
        travel = _heading(points[k - 1], points[k]) if k > 0 else None
        poses.append((Pose(points[k][0], points[k][1], start_yaw if travel is None else travel), 0))
    start, target = points[0], points[-1]
    meta = {
        "source": "landmark_rxr",
        "scan": sub.scan,
        "instruction_id": sub.instruction_id,
        "path_id": sub.path_id,
        "sub_index": sub.index,
        "num_sub_instructions": sub.count,
        "viewpoints": list(sub.viewpoints),
        "start_viewpoint": sub.viewpoints[0],
        "target_viewpoint": sub.viewpoints[-1],
        "start_z": start[2],
        "target_z": target[2],
        "language": sub.language,
    }
    return Episode(
        scene_id=sub.scan,
        start=Pose(start[0], start[1], start_yaw),
        instruction=sub.text,
        target_xy=(target[0], target[1]),
        window=poses,
        timestep=0,
        meta=meta,
    )


def to_episodes(
    subs: Iterable[SubInstruction],
    viewpoint_positions: Mapping[str, Mapping[str, Position]],
    window_size: int = 3,
) -> tuple[list[Episode], Counter[str]]:
    """One episode per sub-instruction, and the reasons for those that could not become one.

    ``viewpoint_positions[scan][viewpoint]`` is the viewpoint's floor point (x, y, z) in the world frame.
    """
    if window_size < 1:
        raise ValueError(f"window_size must be >= 1, got {window_size}")
    episodes: list[Episode] = []
    skipped: Counter[str] = Counter()
    for sub in subs:
        try:
            episodes.append(_episode(sub, viewpoint_positions, window_size))
        except _Skip as skip:
            skipped[skip.reason] += 1
    return episodes, skipped


def group_by_start(episodes: Iterable[Episode]) -> list[list[Episode]]:
    """Episodes grouped by shared start (scene, start viewpoint, start pose, timestep), in first-seen order.

    One observation serves a whole group. Sub-instructions leaving one viewpoint towards different next
    viewpoints face differently, so they start from different poses and fall in different groups.
    """
    groups: dict[tuple, list[Episode]] = {}
    for episode in episodes:
        key = (episode.scene_id, episode.meta.get("start_viewpoint"), episode.start, episode.timestep)
        groups.setdefault(key, []).append(episode)
    return list(groups.values())


def load_connectivity(path: str | Path) -> dict[str, Position]:
    """Floor positions of the included viewpoints of one Matterport3D ``<scan>_connectivity.json``.

    Each entry has ``image_id``, ``pose`` (16 floats, a row-major 4×4 camera-to-world matrix, z up),
    ``included``, ``unobstructed`` and ``height`` (the camera's height above the floor). The floor point is
    (pose[3], pose[7], pose[11] − height). Entries that are excluded or malformed are left out.
    """
    path = Path(path)
    try:
        entries = json.loads(_read_text(path))
    except json.JSONDecodeError as error:
        raise LandmarkRxRError(f"{path} is not JSON: {error}") from error
    if not isinstance(entries, list):
        raise LandmarkRxRError(f"{path}: a connectivity file holds a list of viewpoints")
    positions: dict[str, Position] = {}
    for entry in entries:
        if not isinstance(entry, dict) or not entry.get("included", True):
            continue
        viewpoint, pose, height = entry.get("image_id"), entry.get("pose"), entry.get("height")
        if not isinstance(viewpoint, str) or not isinstance(pose, list) or len(pose) != 16:
            continue
        numbers = [*pose, height]
        if not all(isinstance(n, int | float) and not isinstance(n, bool) for n in numbers):
            continue
        positions[viewpoint] = (float(pose[3]), float(pose[7]), float(pose[11]) - float(height))
    return positions


def load_connectivity_dir(directory: str | Path, scans: Iterable[str]) -> dict[str, dict[str, Position]]:
    """``{scan: load_connectivity(directory / f"{scan}_connectivity.json")}`` for the scans whose file exists.

    A scan without a file is left out (its episodes are then counted as "unknown scan").
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise LandmarkRxRError(f"connectivity directory {directory} does not exist")
    found = {}
    for scan in sorted(set(scans)):
        path = directory / f"{scan}_connectivity.json"
        if path.is_file():
            found[scan] = load_connectivity(path)
    return found


class LandmarkRxR:
    """The episodes of one Landmark-RxR file, by scan. ``report`` says what was read and skipped.

    Viewpoint positions come either from ``viewpoint_positions`` (``{scan: {viewpoint: (x, y, z)}}``, floor
    points) or from the ``<scan>_connectivity.json`` files in ``connectivity_dir``; give exactly one.
    """

    def __init__(
        self,
        path: str | Path,
        viewpoint_positions: Mapping[str, Mapping[str, Position]] | None = None,
        *,
        connectivity_dir: str | Path | None = None,
        window_size: int = 3,
    ) -> None:
        if (viewpoint_positions is None) == (connectivity_dir is None):
            raise ValueError("give exactly one of viewpoint_positions and connectivity_dir")
        subs, self.report = read_sub_instructions(path)
        if connectivity_dir is not None:
            viewpoint_positions = load_connectivity_dir(connectivity_dir, (sub.scan for sub in subs))
        episodes, self.report.skipped_sub_instructions = to_episodes(subs, viewpoint_positions, window_size)
        self.report.episodes = len(episodes)
        self._by_scan: dict[str, list[Episode]] = {}
        for episode in episodes:
            self._by_scan.setdefault(episode.scene_id, []).append(episode)

    def scans(self) -> list[str]:
        """Scans with at least one episode, sorted."""
        return sorted(self._by_scan)

    def episodes(self, scan: str) -> list[Episode]:
        """The scan's episodes in file order (empty for an unknown scan)."""
        return list(self._by_scan.get(scan, ()))

    def groups(self, scan: str) -> list[list[Episode]]:
        """The scan's episodes grouped by shared start (:func:`group_by_start`)."""
        return group_by_start(self._by_scan.get(scan, ()))

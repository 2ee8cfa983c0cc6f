"""The shipped pretrained foundation: one folder per model under ``src/beacon/zoo/`` (docs/foundation.md).

Each folder holds weights as safetensors only (never a pickle) beside their JSON configs, ``card.json`` (the command
and commit that built it, the data it saw, its metrics and the sha256 and size of every file) and ``README.md``, the
same card for people. A file is handed out only after its size and sha256 match the card; a truncated, altered or
unlisted file is refused, named.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

#: Where the shipped folders are.
ZOO_DIR = Path(__file__).resolve().parent
CARD = "card.json"
README = "README.md"


class ZooIntegrityError(ValueError):
    """A shipped file that does not match its model card."""


def entries() -> list[str]:
    """The names of the shipped folders."""
    return sorted(p.name for p in ZOO_DIR.iterdir() if (p / CARD).is_file())


def is_entry(name: str) -> bool:
    """Whether ``name`` is a shipped folder (not a path)."""
    return "/" not in name and (ZOO_DIR / name / CARD).is_file()


def card(name: str, root: Path = ZOO_DIR) -> dict[str, Any]:
    """The model card of folder ``name``."""
    path = root / name / CARD
    if not path.is_file():
        raise FileNotFoundError(f"no shipped model {name!r} (no {path}); shipped: {', '.join(entries()) or 'none'}")
    return json.loads(path.read_text())


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def verified_file(name: str, file: str, root: Path = ZOO_DIR) -> Path:
    """``root/name/file`` once its size and sha256 match the folder's card; ZooIntegrityError naming it if not."""
    listed = card(name, root).get("files", {})
    path = root / name / file
    if file not in listed:
        raise ZooIntegrityError(f"{path} is not listed in {root / name / CARD}")
    if not path.is_file():
        raise ZooIntegrityError(f"{path} is listed in its card but missing")
    expected = listed[file]
    if path.stat().st_size != expected["bytes"]:
        raise ZooIntegrityError(
            f"{path} has {path.stat().st_size} bytes, its card says {expected['bytes']}: truncated or replaced"
        )
    if sha256(path) != expected["sha256"]:
        raise ZooIntegrityError(f"{path} does not match the sha256 in its card: altered or corrupted")
    return path


def file_entries(folder: Path) -> dict[str, dict[str, Any]]:
    """``{file: {"sha256", "bytes"}}`` of every file in ``folder`` but the card itself, for a card."""
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.name not in (CARD, README))
    return {p.name: {"sha256": sha256(p), "bytes": p.stat().st_size} for p in files}


def verified_folder(name: str, root: Path = ZOO_DIR) -> Path:
    """``root/name`` once every file its card lists is verified (:func:`verified_file`) and it holds no other."""
    folder = root / name
    listed = card(name, root).get("files", {})
    unlisted = sorted(p.name for p in folder.iterdir() if p.is_file() and p.name not in (CARD, README, *listed))
    if unlisted:
        raise ZooIntegrityError(f"{folder} holds files its card does not list: {', '.join(unlisted)}")
    for file in listed:
        verified_file(name, file, root)
    return folder


def write_card(folder: Path, content: dict[str, Any]) -> dict[str, Any]:
    """Write ``folder/card.json`` (``content`` plus the sha256 and size of every safetensors file in ``folder``)
    and ``folder/README.md``, the same card for people; returns the card."""
    folder = Path(folder)
    full = {**content, "files": file_entries(folder)}
    (folder / CARD).write_text(json.dumps(full, indent=1, sort_keys=False) + "\n")
    lines = [f"# {full.get('name', folder.name)}", "", full.get("description", ""), ""]
    for key in ("built_by", "architecture", "data", "metrics"):
        if key in full:
            lines += [f"## {key.replace('_', ' ')}", "", "```json", json.dumps(full[key], indent=1), "```", ""]
    lines += ["## files", "", "| file | bytes | sha256 |", "|---|---:|---|"]
    lines += [f"| {name} | {entry['bytes']} | `{entry['sha256']}` |" for name, entry in full["files"].items()]
    (folder / "README.md").write_text("\n".join(lines) + "\n")
    return full

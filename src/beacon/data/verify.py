"""``python -m beacon.data.verify data.root=DIR``: check every file of a built dataset against its manifest.

Exits 0 when everything matches; otherwise prints each missing or corrupted file and exits 1. A Hydra app of
``paths`` and ``data`` (conf/data.verify.yaml); it writes no file.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from beacon.config import command
from beacon.data.store import DatasetError, read_manifest, sha256_file


def verify(root: str | Path) -> list[str]:
    """Problems found under ``root`` (empty when the dataset matches its manifest)."""
    root = Path(root)
    try:
        manifest = read_manifest(root)
    except DatasetError as error:
        return [str(error)]
    problems = []
    for split, info in sorted(manifest["splits"].items()):
        index = root / split / "index.json"
        if not index.is_file():
            problems.append(f"missing: {index}")
        elif sha256_file(index) != info["index_sha256"]:
            problems.append(f"corrupted: {index} (checksum differs from the manifest)")
        for chunk in info["chunks"]:
            path = root / split / chunk["file"]
            if not path.is_file():
                problems.append(f"missing: {path}")
            elif path.stat().st_size != chunk["bytes"] or sha256_file(path) != chunk["sha256"]:
                problems.append(f"corrupted: {path} (checksum differs from the manifest)")
    return problems


@command("data.verify")
def main(cfg: DictConfig) -> None:
    root = cfg.data.root
    problems = verify(root)
    if problems:
        print(f"{root}: {len(problems)} problem(s)")
        for problem in problems:
            print(f"  {problem}")
        raise SystemExit(1)
    manifest = read_manifest(root)
    counts = ", ".join(f"{s} {i['samples']} samples / {len(i['chunks'])} chunks" for s, i in manifest["splits"].items())
    print(f"{root}: ok ({counts})")


if __name__ == "__main__":
    main()

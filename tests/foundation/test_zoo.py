"""The shipped-foundation folders: a file is handed out only when its size and sha256 match the card."""

from __future__ import annotations

import json

import pytest
import torch
from safetensors.torch import save_file

from beacon import zoo


@pytest.fixture
def shipped(tmp_path):
    folder = tmp_path / "tiny-thing"
    folder.mkdir()
    save_file({"w": torch.arange(6.0).reshape(2, 3)}, folder / "model.safetensors")
    card = zoo.write_card(folder, {"name": "tiny-thing", "built_by": {"command": "python -m beacon.pretrain"}})
    return tmp_path, folder, card


def test_a_matching_file_is_handed_out_and_the_card_lists_it(shipped) -> None:
    root, folder, card = shipped
    assert zoo.verified_file("tiny-thing", "model.safetensors", root) == folder / "model.safetensors"
    listed = card["files"]["model.safetensors"]
    assert listed["bytes"] == (folder / "model.safetensors").stat().st_size
    assert listed["sha256"] == zoo.sha256(folder / "model.safetensors")
    assert json.loads((folder / "card.json").read_text())["files"] == card["files"]
    assert "model.safetensors" in (folder / "README.md").read_text()


def test_a_truncated_file_is_refused_by_name(shipped) -> None:
    root, folder, _ = shipped
    data = (folder / "model.safetensors").read_bytes()
    (folder / "model.safetensors").write_bytes(data[:-8])
    with pytest.raises(zoo.ZooIntegrityError, match=r"model\.safetensors has .* bytes.*truncated"):
        zoo.verified_file("tiny-thing", "model.safetensors", root)


def test_an_altered_file_of_the_same_size_is_refused(shipped) -> None:
    root, folder, _ = shipped
    data = bytearray((folder / "model.safetensors").read_bytes())
    data[-1] ^= 0xFF
    (folder / "model.safetensors").write_bytes(bytes(data))
    with pytest.raises(zoo.ZooIntegrityError, match="does not match the sha256"):
        zoo.verified_file("tiny-thing", "model.safetensors", root)


def test_unlisted_missing_and_unknown(shipped) -> None:
    root, folder, _ = shipped
    with pytest.raises(zoo.ZooIntegrityError, match="not listed"):
        zoo.verified_file("tiny-thing", "other.safetensors", root)
    (folder / "model.safetensors").unlink()
    with pytest.raises(zoo.ZooIntegrityError, match="missing"):
        zoo.verified_file("tiny-thing", "model.safetensors", root)
    with pytest.raises(FileNotFoundError, match="no shipped model 'nope'"):
        zoo.card("nope", root)


def test_every_shipped_folder_matches_its_card() -> None:
    """What the repository ships (src/beacon/zoo/) passes its own check, file by file."""
    for name in zoo.entries():
        assert zoo.verified_folder(name) == zoo.ZOO_DIR / name
        assert all(p.suffix in (".safetensors", ".json", ".md") for p in (zoo.ZOO_DIR / name).iterdir())

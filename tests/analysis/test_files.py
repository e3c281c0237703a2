"""Output files written whole: a failed write leaves the old file, or none, and no leftover."""

from __future__ import annotations

import errno
from pathlib import Path
from typing import BinaryIO

import pytest

from analysis.files import partial_path, write_text_whole, write_whole


def test_a_write_replaces_the_file_whole(tmp_path: Path) -> None:
    path = tmp_path / "metrics.json"
    write_text_whole(path, "old\n")
    write_text_whole(path, "new\n")
    assert path.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_a_failed_write_keeps_the_old_file_and_leaves_nothing_beside_it(tmp_path: Path) -> None:
    path = tmp_path / "force.png"
    write_text_whole(path, "old")

    def full_disk(f: BinaryIO) -> None:
        f.write(b"half a file")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        write_whole(path, full_disk)
    assert path.read_text() == "old"
    assert not partial_path(path).exists()
    with pytest.raises(OSError, match="No space left"):
        write_whole(tmp_path / "new.png", full_disk)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["force.png"]

"""Output files written whole: into a hidden file beside the name first, then renamed over it.

A full disk, an error while writing, a kill or a power cut between the two leaves the file as it
was (or none), never half of one; the hidden file of a failed write is removed.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO


def partial_path(path: Path) -> Path:
    """Where ``write_whole`` writes ``path`` before renaming it: ``.NAME.partial`` beside it."""
    return path.with_name(f".{path.name}.partial")


def write_whole(path: Path, write: Callable[[BinaryIO], object]) -> Path:
    """Calls ``write`` on a binary file beside ``path``, then renames that file to ``path``;
    on any exception removes it and raises. Returns ``path``."""
    path = Path(path)
    fresh = partial_path(path)
    try:
        with open(fresh, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())  # on disk before the rename makes it the file
        os.replace(fresh, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(fresh)
        raise
    return path


def write_text_whole(path: Path, text: str) -> Path:
    """``write_whole`` of a UTF-8 text."""
    data = text.encode("utf-8")
    return write_whole(path, lambda f: f.write(data))


def write_figure(path: Path, figure: Any, dpi: float) -> Path:
    """``write_whole`` of a matplotlib figure as a PNG at ``dpi``."""
    return write_whole(path, lambda f: figure.savefig(f, dpi=dpi, format="png"))

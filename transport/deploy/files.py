"""Writing generated files: each atomically (a temporary file in the same directory, then a
rename), never over an existing different file unless forced."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from transport.wire.errors import TransportError


class DeployError(TransportError, ValueError):
    """A deployment file cannot be generated or written (the message names it)."""


@dataclass(frozen=True, slots=True)
class Written:
    """What happened to one file.

    Attributes:
        path: the file.
        action: ``written`` (new), ``replaced`` (different, forced) or ``unchanged``.
    """

    path: Path
    action: str


def write_files(
    files: Mapping[str, str], out_dir: str | Path, force: bool = False
) -> list[Written]:
    """Writes ``files`` (name -> text) into ``out_dir`` (created if missing).

    Every file is checked before any is written: an existing file with other contents is
    refused (unless ``force``), so a refusal leaves the directory as it was.

    Raises:
        DeployError: a file exists with other contents (without ``force``), a name is not a
            plain file name, or writing failed.
    """
    out = Path(out_dir)
    plan: list[tuple[Path, str, str]] = []
    refused = []
    for name, text in files.items():
        if not name or Path(name).name != name:
            raise DeployError(f"file name {name!r}: allowed a plain name such as router.json5")
        path = out / name
        try:
            old = path.read_text(encoding="utf-8") if path.exists() else None
        except (OSError, UnicodeDecodeError) as exc:
            raise DeployError(f"{path}: cannot read the existing file ({exc})") from None
        if old == text:
            plan.append((path, text, "unchanged"))
        elif old is None:
            plan.append((path, text, "written"))
        elif force:
            plan.append((path, text, "replaced"))
        else:
            refused.append(str(path))
    if refused:
        raise DeployError(
            f"{', '.join(refused)}: exists with other contents; nothing written "
            "(--force replaces it)"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DeployError(f"{out}: cannot create the directory ({exc.strerror})") from None
    for path, text, action in plan:
        if action != "unchanged":
            _atomic_write(path, text)
    return [Written(path, action) for path, _text, action in plan]


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise DeployError(f"{path}: cannot write ({exc.strerror})") from None

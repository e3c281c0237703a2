"""Shared-memory segments in ``/dev/shm``: which exist, which a live process still holds, and
which were left behind since a snapshot."""

from __future__ import annotations

import os
from pathlib import Path

SHM = Path("/dev/shm")


def segments() -> set[str]:
    """Names of the files in ``/dev/shm`` now."""
    try:
        return {p.name for p in SHM.iterdir() if p.is_file()}
    except OSError:
        return set()


def held() -> set[str]:
    """Names of ``/dev/shm`` files some live process maps or holds open."""
    names: set[str] = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            maps = (proc / "maps").read_text()
        except OSError:
            continue
        for line in maps.splitlines():
            at = line.find("/dev/shm/")
            if at >= 0:
                names.add(line[at + len("/dev/shm/") :].split(" ")[0])
        try:
            for fd in (proc / "fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("/dev/shm/"):
                    names.add(target[len("/dev/shm/") :])
        except OSError:
            continue
    return names


def leaked_since(before: set[str]) -> set[str]:
    """Segments that appeared since ``before`` and that no live process holds: left behind
    (those held belong to processes still running, e.g. another run on the machine)."""
    new = segments() - before
    return new - held() if new else set()

"""Suite-wide checks: the tests leave no shared-memory segment behind.

A segment in ``/dev/shm`` that appeared during the run and that no live process maps any more
at its end was leaked by something the tests started (a Zenoh session with shared memory on, a
``multiprocessing.shared_memory`` block of a killed process). The run then fails, naming the
segments, and removes them so that the next run starts clean. Segments still mapped belong to
processes that are alive (another run on the machine), so they are left alone.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHM = Path("/dev/shm")
_before: set[str] = set()


def _segments() -> set[str]:
    try:
        return {p.name for p in SHM.iterdir() if p.is_file()}
    except OSError:
        return set()


def _mapped() -> set[str]:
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


def pytest_sessionstart(session: pytest.Session) -> None:
    _before.update(_segments())


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    leaked = sorted(_segments() - _before - _mapped())
    if not leaked:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    text = f"the tests leaked {len(leaked)} /dev/shm segment(s): {', '.join(leaked[:20])}"
    if reporter is not None:
        reporter.write_line(text, red=True)
    for name in leaked:
        (SHM / name).unlink(missing_ok=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED

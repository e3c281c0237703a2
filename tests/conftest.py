"""Suite-wide checks: the tests leave no shared-memory segment behind.

A segment in ``/dev/shm`` that appeared during the run and that no live process maps any more
at its end was leaked by something the tests started (a Zenoh session with shared memory on, a
``multiprocessing.shared_memory`` block of a killed process). The run then fails, naming the
segments, and removes them so that the next run starts clean. Segments still mapped belong to
processes that are alive (another run on the machine), so they are left alone.
"""

from __future__ import annotations

import pytest

from tests import shm

_before: set[str] = set()


def pytest_sessionstart(session: pytest.Session) -> None:
    _before.update(shm.segments())


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    leaked = sorted(shm.leaked_since(_before))
    if not leaked:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    text = f"the tests leaked {len(leaked)} /dev/shm segment(s): {', '.join(leaked[:20])}"
    if reporter is not None:
        reporter.write_line(text, red=True)
    for name in leaked:
        (shm.SHM / name).unlink(missing_ok=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED

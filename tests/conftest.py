"""Suite-wide set-up and checks.

Controllers started by the tests (``omnisurf demo``, ``omnisurf controller``) put their local
control socket in ``$OMNISURF_RUNTIME_DIR``: one directory per test session (and per parallel
worker), so that two runs on one machine (or a developer's controller beside the tests) never
refuse each other's robot names; removed at the end.

The tests leave no shared-memory segment behind.

A segment in ``/dev/shm`` that appeared during the run and that no live process maps any more
at its end was leaked by something the tests started (a Zenoh session with shared memory on, a
``multiprocessing.shared_memory`` block of a killed process). The run then fails, naming the
segments. Nothing is removed: a segment another program on the machine is about to open (a
named semaphore between its creation and its child's ``sem_open``) looks the same from here, and
deleting it would break that program; each run compares with its own start.
"""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

from tests import shm

_before: set[str] = set()
RUNTIME_DIR_ENV = "OMNISURF_RUNTIME_DIR"  # transport.service.local_control.RUNTIME_DIR_ENV
_runtime_dir: list[str] = []


def pytest_sessionstart(session: pytest.Session) -> None:
    _before.update(shm.segments())
    # Each parallel worker (pytest-xdist sets PYTEST_XDIST_WORKER) is a session of its own: two
    # workers' controllers of one robot name must not meet in one directory.
    if RUNTIME_DIR_ENV not in os.environ or "PYTEST_XDIST_WORKER" in os.environ:
        _runtime_dir.append(tempfile.mkdtemp(prefix="omnisurf-tests-"))
        os.environ[RUNTIME_DIR_ENV] = _runtime_dir[0]


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    for directory in _runtime_dir:
        shutil.rmtree(directory, ignore_errors=True)
    leaked = sorted(shm.leaked_since(_before))
    if not leaked:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    text = f"the tests leaked {len(leaked)} /dev/shm segment(s): {', '.join(leaked[:20])}"
    if reporter is not None:
        reporter.write_line(text, red=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED


# The longest files, longest first (a CI run's `--durations`, summed per file). The two test
# processes take whole files in collection order (`--dist loadfile`), so a long file collected
# last ran on alone for minutes after the rest had finished; started first, it runs beside them.
LONGEST_FIRST = (
    "tests/console/test_console_features_browser.py",
    "tests/console/test_console_browser.py",
    "tests/console/test_console_replay_browser.py",
    "tests/tuning/test_ray.py",
    "tests/tuning/test_tune.py",
    "tests/transport/relay/test_relay_end_to_end.py",
    "tests/transport/service/test_recording_disk_full.py",
    "tests/cli/test_reset_command.py",
    "tests/transport/ros_gateway/test_preflight.py",
    "tests/console/test_command_seat_browser.py",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Puts the files of ``LONGEST_FIRST`` first, in its order; the rest keep theirs."""
    rank = {path: k for k, path in enumerate(LONGEST_FIRST)}
    root = config.rootpath

    def key(item: pytest.Item) -> int:
        try:
            rel = item.path.relative_to(root).as_posix()
        except ValueError:
            return len(rank)
        return rank.get(rel, len(rank))

    items.sort(key=key)  # stable: within a file and among the rest, the collected order

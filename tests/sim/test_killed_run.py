"""``kill -9 -- -PGID`` of a running ``omnisurf run`` (what a supervisor or a container stop
does) leaves no process of its group and no shared-memory segment of its own behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests import shm

REPO = Path(__file__).resolve().parents[2]


def _group_members(pgid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _world_in(pgid: int) -> bool:
    """A world process (``python -m sim.world_process``) is among the group's members."""
    for pid in _group_members(pgid):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except (FileNotFoundError, ProcessLookupError):
            continue
        if b"sim.world_process" in argv:
            return True
    return False


def test_a_killed_process_group_of_a_run_leaves_nothing_behind(tmp_path: Path) -> None:
    before = shm.segments()
    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omnisurf_cli.main",
            "run",
            "scenarios/pipe_brushing.toml",
            "--out",
            str(tmp_path / "out"),
        ],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        process_group=0,
    )
    try:
        # Running: the world process is up beside it in the group (other children come and go:
        # a library probing its shared object's version in a python -c of its own, at import).
        deadline = time.monotonic() + 120.0
        while not _world_in(run.pid) and time.monotonic() < deadline:
            assert run.poll() is None, "the run ended before it was killed"
            time.sleep(0.05)
        assert _world_in(run.pid), "the world process never started"
    finally:
        os.killpg(run.pid, signal.SIGKILL)
        run.wait(timeout=30)
    deadline = time.monotonic() + 20.0
    while _group_members(run.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _group_members(run.pid) == []
    left = shm.leaked_since(before)
    assert left == set(), f"left behind in /dev/shm: {left}"

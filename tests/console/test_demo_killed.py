"""A SIGKILLed ``omnisurf demo`` (the demo alone, not its group: what a terminal or a supervisor
does when Ctrl-C seems slow) leaves no controller or world process behind."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from transport.wire.session import free_tcp_endpoint

REPO = Path(__file__).resolve().parents[2]


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def _has_world(pids: set[int]) -> bool:
    for pid in pids:
        try:
            if b"sim.world_process" in Path(f"/proc/{pid}/cmdline").read_bytes():
                return True
        except (FileNotFoundError, ProcessLookupError):
            continue
    return False


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _gone_after(pids: set[int], since: float, timeout: float) -> dict[int, float | None]:
    """Seconds after ``since`` [monotonic s] at which each process was first seen gone or a zombie,
    looked for every 2 ms: when it went, not when a slow check got round to it (None: still
    running ``timeout`` [s] after ``since``)."""
    gone: dict[int, float | None] = dict.fromkeys(pids)
    while any(t is None for t in gone.values()) and time.monotonic() < since + timeout:
        for pid in pids:
            if gone[pid] is None and not _alive(pid):
                gone[pid] = time.monotonic() - since
        time.sleep(0.002)
    return gone


def _name(pid: int) -> str:
    """The module a python process runs and its first argument, with its pid."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
    except (FileNotFoundError, ProcessLookupError):
        argv = []
    return " ".join([*argv[2:4], str(pid)])


def test_a_killed_demo_takes_its_controller_and_world_with_it() -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    demo = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "demo", "--no-browser", "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        process_group=0,
    )
    try:
        assert demo.stdout is not None
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            line = demo.stdout.readline()
            if not line or re.search(r"controller on tcp/", line):
                break
        threading.Thread(target=demo.stdout.read, daemon=True).start()  # keep draining
        # The controller and its world process are up under the demo.
        deadline = time.monotonic() + 60.0
        while not _has_world(family := _descendants(demo.pid)) and time.monotonic() < deadline:
            assert demo.poll() is None, "the demo ended by itself"
            time.sleep(0.05)
        assert _has_world(family), "the controller's world process never started"
        names = {pid: _name(pid) for pid in family}
        killed_at = time.monotonic()
        os.kill(demo.pid, signal.SIGKILL)  # the demo alone
        gone = _gone_after(family, killed_at, 10.0)
        demo.wait(timeout=10)
        left = [names[p] for p, t in gone.items() if t is None]
        assert left == [], f"left running 10 s after the demo's SIGKILL: {left}"
        took = {names[p]: round(t, 3) for p, t in gone.items() if t is not None}
        print(f"gone after the demo's SIGKILL [s]: {took}")
        assert max(took.values()) < 2.0, f"the demo's children took this long to go [s]: {took}"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(demo.pid, signal.SIGKILL)  # leave nothing behind a failed test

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
        os.kill(demo.pid, signal.SIGKILL)  # the demo alone
        demo.wait(timeout=10)
        killed_at = time.monotonic()
        while any(_alive(p) for p in family) and time.monotonic() < killed_at + 10.0:
            time.sleep(0.02)
        gone_after = time.monotonic() - killed_at
        left = [p for p in family if _alive(p)]
        assert left == [], f"left running after the demo's SIGKILL: {left}"
        assert gone_after < 2.0, f"the demo's children took {gone_after:.2f} s to go"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(demo.pid, signal.SIGKILL)  # leave nothing behind a failed test

"""``omnisurf console`` in a subprocess, for the tests of its hardening."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from transport.wire.session import free_tcp_endpoint

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A free TCP port on loopback."""
    return int(free_tcp_endpoint().rsplit(":", 1)[1])


def start_console(
    port: int, *extra: str, env: dict[str, str] | None = None, output: list[str] | None = None
) -> subprocess.Popen[str]:
    """``omnisurf console`` joined to no controller (the GUI is built without one), once it
    printed its URL; its output lines go to ``output`` while it runs. Without ``env``, the
    environment holds no credential."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omnisurf_cli.main",
            "console",
            "--port",
            str(port),
            "--connect",
            free_tcp_endpoint(),
            *extra,
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env if env is not None else {**os.environ, "OMNISURF_CONSOLE_TOKEN": ""},
    )
    assert proc.stdout is not None
    lines = output if output is not None else []
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if re.search(r"omnisurf console at https?://", line):
            threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
            return proc
    proc.kill()
    pytest.fail(f"omnisurf console did not print its URL: {''.join(lines)}")


def wait_output(output: list[str], text: str, timeout: float = 20.0) -> str:
    """The output so far once a line holds ``text`` (or the deadline passed)."""
    deadline = time.monotonic() + timeout
    while not any(text in line for line in output) and time.monotonic() < deadline:
        time.sleep(0.05)
    return "".join(output)


def run_console(*args: str) -> subprocess.CompletedProcess[str]:
    """``omnisurf console ARGS`` run to its end (no credential in the environment)."""
    return subprocess.run(
        [sys.executable, "-m", "omnisurf_cli.main", "console", "--port", str(free_port()), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "OMNISURF_CONSOLE_TOKEN": ""},
        timeout=120,
    )


def stop(proc: subprocess.Popen[str]) -> None:
    """SIGINT, then a kill after 10 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

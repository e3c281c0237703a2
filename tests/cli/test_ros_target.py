"""``omnisurf controller --target ros`` is the real robot's path: it loads no MuJoCo and nothing
of ``sim``, and with no robot on the network it waits for one and stops cleanly on SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from transport.wire.session import free_tcp_endpoint

REPO = Path(__file__).resolve().parents[2]
DEADLINE_S = 120.0  # start-up on a loaded machine: imports (pinocchio, Zenoh) and the session


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _imported(stderr_lines: list[str]) -> set[str]:
    """Module names from ``python -X importtime`` lines (``import time: self | total | name``)."""
    names = set()
    for line in stderr_lines:
        if line.startswith("import time:") and line.count("|") == 2:
            names.add(line.rsplit("|", 1)[1].strip())
    return names


def test_the_ros_target_waits_for_the_robot_without_loading_mujoco(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()  # nothing listens there: no robot, no bridge
    proc = subprocess.Popen(
        [
            sys.executable,
            "-X",
            "importtime",
            "-m",
            "omnisurf_cli.main",
            "controller",
            "--target",
            "ros",
            "--connect",
            endpoint,
            "--no-record",
        ],
        cwd=tmp_path,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(REPO)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, ended as a whole below
    )
    pgid = proc.pid
    lines: list[str] = []
    waiting = threading.Event()

    def read_stderr() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line.rstrip("\n"))
            if "waiting for the robot" in line:
                waiting.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + DEADLINE_S
        while not waiting.wait(0.1):
            assert proc.poll() is None, "exited early:\n" + "\n".join(lines[-40:])
            assert time.monotonic() < deadline, "never waited for the robot:\n" + "\n".join(
                lines[-40:]
            )
        assert f"waiting for the robot on ['{endpoint}']" in "\n".join(lines)
        maps = Path(f"/proc/{proc.pid}/maps").read_text()
        assert maps.strip(), "no memory map read"
        mapped = {line.split(maxsplit=5)[5] for line in maps.splitlines() if len(line.split()) > 5}
        assert [m for m in mapped if "mujoco" in m.lower()] == []
        assert any("zenoh" in m.lower() for m in mapped), "the session's library is not mapped"
        modules = _imported(lines)
        assert "transport.ros_gateway.robot" in modules
        assert sorted(m for m in modules if m.split(".")[0] in ("sim", "mujoco")) == []

        os.killpg(pgid, signal.SIGTERM)
        proc.wait(timeout=30.0)
        reader.join(timeout=10.0)
        assert proc.returncode == 0, "\n".join(lines[-40:])
        assert not [line for line in lines if line.startswith("error")], lines[-40:]
        deadline = time.monotonic() + 30.0
        while _group_alive(pgid):
            assert time.monotonic() < deadline, "a process of its group is still running"
            time.sleep(0.05)
    finally:
        if _group_alive(pgid):
            os.killpg(pgid, signal.SIGKILL)
        if proc.poll() is None:
            proc.wait(timeout=10.0)
        reader.join(timeout=10.0)
        assert proc.stdout is not None and proc.stderr is not None
        proc.stdout.close()
        proc.stderr.close()


def test_a_controller_open_to_the_network_without_tls_and_authentication_is_refused() -> None:
    import subprocess
    import sys

    for endpoint in ("tcp/0.0.0.0:7599", "tcp/192.0.2.7:7599", "tcp/robot-hub.lan:7447"):
        done = subprocess.run(
            [sys.executable, "-m", "omnisurf_cli.main", "controller", "--listen", endpoint,
             "--no-record"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert done.returncode == 2, (endpoint, done.stderr[-1000:])
        assert "without TLS or authentication" in done.stderr and "--zenoh-config" in done.stderr

"""``omnisurf reset --robot NAME``: on the controller's host, a latched E-stop of a running
``omnisurf controller`` is shown and reset once confirmed; the controller's socket is 0600 in a
0700 directory, a second controller of the robot is refused, and the socket is gone at exit. The
refusal while the cause holds: tests/transport/service/test_service_robot_fault.py."""

from __future__ import annotations

import os
import secrets
import signal
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from tests.waits import wait_until
from transport.wire import codec, keys, operator_messages
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

REPO = Path(__file__).resolve().parents[2]
ROBOT = "resetbot"
START_S = 120.0  # start-up on a loaded machine: imports, the world's process, the session


def _omnisurf(*args: str) -> list[str]:
    """The ``omnisurf`` command line of ``args``."""
    exe = Path(sys.executable).with_name("omnisurf")
    if exe.exists():
        return [str(exe), *args]
    return [sys.executable, "-m", "omnisurf_cli.main", *args]


def _wait(what: str, predicate: Callable[[], bool], timeout: float) -> None:
    wait_until(what, predicate, timeout, poll=0.02)


class _Console:
    """A console's session: the controller's state, and mode requests with its own secret."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self.state: Any = None
        self.secret = secrets.token_hex(16)
        self.alive = threading.Event()
        session.declare_subscriber(keys.state(ROBOT), self._on_state)
        session.liveliness().declare_subscriber(
            keys.alive(ROBOT),
            lambda s: self.alive.set() if s.kind == zenoh.SampleKind.PUT else None,
            history=True,
        )

    def _on_state(self, sample: Any) -> None:
        self.state = codec.decode_sample(sample, t.CONTROLLER_STATE)[0]

    def estop(self) -> Any:
        msg = operator_messages.mode_request_to_msg(
            "estop", stamp=time.monotonic(), seq=1, console_id="c1", console_secret=self.secret
        )
        for _ in range(100):
            replies = list(
                self.session.get(
                    keys.mode(ROBOT),
                    payload=codec.encode(msg),
                    encoding=codec.encoding_of(t.MODE_REQUEST),
                    timeout=2.0,
                )
            )
            if replies and replies[0].ok is not None:
                return codec.decode_sample(replies[0].ok, t.MODE_REPLY)[0]
            time.sleep(0.05)
        raise AssertionError("no reply to the estop")


@pytest.fixture
def controller(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], _Console, Path]]:
    runtime_dir = tmp_path / "rt"
    endpoint = free_tcp_endpoint()
    env = {**os.environ, "OMNISURF_RUNTIME_DIR": str(runtime_dir), "PYTHONUNBUFFERED": "1"}
    session = open_session(connect=[endpoint])
    console = _Console(session)
    proc = subprocess.Popen(
        _omnisurf("controller", "--target", "sim", "--robot", ROBOT, "--listen", endpoint)
        + ["--no-record"],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait("the controller's liveliness token", console.alive.is_set, START_S)
        _wait("its state", lambda: console.state is not None, 10.0)
        yield proc, console, runtime_dir
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        session.close()


def _reset(runtime_dir: Path, *args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        _omnisurf("reset", "--robot", ROBOT, *args),
        cwd=REPO,
        env={**os.environ, "OMNISURF_RUNTIME_DIR": str(runtime_dir)},
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_reset_shows_the_cause_asks_and_resets_a_latched_estop(
    controller: tuple[subprocess.Popen[str], _Console, Path],
) -> None:
    proc, console, runtime_dir = controller
    sock = runtime_dir / f"{ROBOT}.sock"
    assert stat.S_ISSOCK(os.lstat(sock).st_mode)
    assert stat.S_IMODE(os.lstat(sock).st_mode) == 0o600
    assert stat.S_IMODE(os.lstat(runtime_dir).st_mode) == 0o700

    done = _reset(runtime_dir, "--yes")
    assert done.returncode == 0 and "nothing to reset" in done.stdout, done

    assert console.estop().accepted
    _wait("stopped", lambda: console.state.mode == "stopped", 5.0)
    done = _reset(runtime_dir, stdin="no\n")  # not confirmed: nothing happens
    assert done.returncode == 1, done
    assert "E-stop by console 'c1' (reset by console 'c1')" in done.stdout, done.stdout
    assert "not reset" in done.stderr
    time.sleep(0.2)
    assert console.state.mode == "stopped"

    done = _reset(runtime_dir, stdin="yes\n")
    assert done.returncode == 0, done
    assert "reset; the controller is idle again" in done.stdout
    _wait("idle", lambda: console.state.mode == "idle", 5.0)

    assert console.estop().accepted
    _wait("stopped again", lambda: console.state.mode == "stopped", 5.0)
    done = _reset(runtime_dir, "--yes")
    assert done.returncode == 0, done
    _wait("idle again", lambda: console.state.mode == "idle", 5.0)

    # A second controller of the same robot on this host is refused before it publishes.
    second = subprocess.run(
        _omnisurf("controller", "--target", "sim", "--robot", ROBOT, "--no-record")
        + ["--listen", free_tcp_endpoint()],
        cwd=REPO,
        env={**os.environ, "OMNISURF_RUNTIME_DIR": str(runtime_dir)},
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert second.returncode == 2, second.stderr[-2000:]
    assert "Traceback" not in second.stderr
    assert f"another controller of robot {ROBOT!r} runs on this host" in second.stderr
    assert f"pid {proc.pid}" in second.stderr
    assert stat.S_ISSOCK(os.lstat(sock).st_mode)  # the first one's socket stays

    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30.0)
    assert proc.returncode == 0, err[-2000:]
    assert not sock.exists()
    done = _reset(runtime_dir, "--yes")
    assert done.returncode == 2 and "no controller of robot 'resetbot' runs" in done.stderr

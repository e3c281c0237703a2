"""``omnisurf replay`` stops cleanly on SIGINT, with its summary, even while it waits for a
subscriber: the signal handler only sets a flag that the waits look at."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytest.importorskip("mcap")

from tests.transport.recording.recorded_run import record_headless_run
from transport.wire import keys  # noqa: E402
from transport.wire.session import free_tcp_endpoint, open_session  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROBOT = "stopbot"


@pytest.fixture(scope="module")
def session_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_headless_run(tmp_path_factory.mktemp("stop"), 0.4)[0]


@pytest.mark.parametrize("extra", [["--wait", "600"], ["--wait", "0", "--hold"]],
                         ids=["waiting-for-a-subscriber", "holding-at-the-end"])  # fmt: skip
def test_sigint_ends_the_replay_with_its_summary(session_mcap: Path, extra: list[str]) -> None:
    endpoint = free_tcp_endpoint()
    exe = Path(sys.executable).with_name("omnisurf")
    argv = [str(exe), "replay", str(session_mcap), "--robot", ROBOT, "--listen", endpoint]
    proc = subprocess.Popen([*argv, *extra], cwd=REPO, stderr=subprocess.PIPE, text=True)
    session = open_session(connect=[endpoint])
    ready = threading.Event()
    try:
        # Its status stream runs once the handlers are installed; it does not match the state key.
        session.declare_subscriber(keys.replay_status(ROBOT), lambda _s: ready.set())
        while not ready.wait(0.1):
            assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)  # far below the 600 s it would otherwise wait
    finally:
        session.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "replayed " in err

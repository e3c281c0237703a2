"""A replay never poses as a robot: it publishes under ``omnisurf_replay/<robot>/`` only, and
``omnisurf replay`` refuses to start under the name of a robot whose controller is alive."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mcap")

from tests.transport.recording.recorded_run import record_headless_run  # noqa: E402
from transport.replay.live_guard import live_controller  # noqa: E402
from transport.wire import keys  # noqa: E402
from transport.wire.session import free_tcp_endpoint, open_session  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROBOT = "guardbot"


@pytest.fixture(scope="module")
def session_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_headless_run(tmp_path_factory.mktemp("guard"), 0.3)[0]


def _replay(path: Path, endpoint: str, robot: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("omnisurf")
    argv = [str(exe), "replay", str(path), "--robot", robot, "--connect", endpoint,
            "--wait", "0"]  # fmt: skip
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120)


def test_replay_refuses_a_live_robots_name_and_runs_under_another(session_mcap: Path) -> None:
    endpoint = free_tcp_endpoint()
    live = open_session(listen=[endpoint])  # stands for a live controller: its token
    token = live.liveliness().declare_token(keys.alive(ROBOT))
    seen: set[str] = set()
    sub = live.declare_subscriber("**", lambda s: seen.add(str(s.key_expr)))
    try:
        refused = _replay(session_mcap, endpoint, ROBOT)
        assert refused.returncode == 2, refused.stderr
        assert "live controller" in refused.stderr and keys.alive(ROBOT) in refused.stderr
        assert not any(k.endswith("/state") for k in seen)  # it published nothing
        other = _replay(session_mcap, endpoint, "otherbot")
        assert other.returncode == 0, other.stderr
        assert keys.state("otherbot", keys.REPLAY_ROOT) in seen
        assert not [k for k in seen if not k.startswith(f"{keys.REPLAY_ROOT}/otherbot/")], seen
    finally:
        sub.undeclare()
        token.undeclare()
        live.close()


def test_live_controller_sees_a_token_only_of_that_robot() -> None:
    endpoint = free_tcp_endpoint()
    live = open_session(listen=[endpoint])
    token = live.liveliness().declare_token(keys.alive(ROBOT))
    probe = open_session(connect=[endpoint])
    try:
        assert live_controller(probe, ROBOT, wait_s=10.0)
        assert not live_controller(probe, "nobody", wait_s=0.3)
    finally:
        token.undeclare()
        probe.close()
        live.close()


def test_key_roots_are_checked() -> None:
    assert keys.state("r") == "omnisurf/r/state"
    assert keys.state("r", keys.REPLAY_ROOT) == "omnisurf_replay/r/state"
    assert keys.replay_status("r") == "omnisurf_replay/r/replay/status"
    with pytest.raises(keys.KeyExprError, match="allowed omnisurf, omnisurf_replay"):
        keys.state("r", "elsewhere")

"""End to end: ``omnisurf replay`` and ``omnisurf console --replay`` in subprocesses, the console
in Debian's chromium through Playwright: it shows the REPLAY marker, draws the recorded robot
and surfaces (the scene nodes read off the browser's websocket), its operator controls are
disabled, its connection reads "replay paused" while paused, its Play and Pause buttons play and
pause the replay, the replay publishes under its own keys only, and nothing reaches a command
key (a real Zenoh subscriber and queryable on ``omnisurf/sim/cmd/**`` and the replay's
``omnisurf_replay/sim/cmd/**``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url, press
from tests.console.scene_frames import SceneFrames
from tests.console.test_console_browser import ARTIFACTS, CHROMIUM
from tests.transport.recording.recorded_run import record_headless_run
from transport.wire import codec, keys
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

ROOT = Path(__file__).resolve().parents[2]
ROBOT = "sim"

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
REPLAY = keys.REPLAY_ROOT


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_headless_run(tmp_path_factory.mktemp("replay"), 3.0)[0]


class Watch:
    """This test's Zenoh session: connected to the replayer (its status), and listening where
    the console connects too, so that every put or query the console makes on a command key
    reaches it (peers do not forward for each other)."""

    def __init__(self, replayer: str, listen: str) -> None:
        self.session = open_session(listen=[listen], connect=[replayer])
        self.lock = threading.Lock()
        self.status: Any = None
        self.states = 0
        self.live_states = 0  # a replay never publishes a live robot's state
        self.command_puts: list[str] = []
        self.command_queries: list[str] = []
        s = self.session
        self.entities = [
            s.declare_subscriber(keys.replay_status(ROBOT), self._on_status),
            s.declare_subscriber(keys.state(ROBOT, REPLAY), self._on_state),
            s.declare_subscriber(keys.state(ROBOT), self._on_live_state),
            s.declare_subscriber(keys.commands(ROBOT), self._on_command),
            s.declare_queryable(keys.commands(ROBOT), self._on_query),
            s.declare_subscriber(keys.commands(ROBOT, REPLAY), self._on_command),
            s.declare_queryable(keys.commands(ROBOT, REPLAY), self._on_query),
        ]

    def _on_status(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.REPLAY_STATUS)
        with self.lock:
            self.status = msg

    def _on_state(self, sample: Any) -> None:
        with self.lock:
            self.states += 1

    def _on_live_state(self, sample: Any) -> None:
        with self.lock:
            self.live_states += 1

    def _on_command(self, sample: Any) -> None:
        with self.lock:
            self.command_puts.append(str(sample.key_expr))

    def _on_query(self, query: Any) -> None:
        with self.lock:
            self.command_queries.append(str(query.key_expr))

    def wait(self, what: str, pred: Callable[[], bool], timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if pred():
                    return
            time.sleep(0.02)
        pytest.fail(f"timed out waiting for {what}")

    def close(self) -> None:
        for entity in self.entities:
            entity.undeclare()
        self.session.close()


def _start(args: list[str]) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    threading.Thread(target=lambda: proc.stderr and proc.stderr.read(), daemon=True).start()
    return proc


def _stop(proc: subprocess.Popen[str]) -> int | None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(15.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None
    return proc.returncode


def _wait_page(page: Any, what: str, pred: Callable[[], bool], timeout: float = 20.0) -> None:
    """Waits in Playwright's own loop (websocket events are delivered while it waits)."""
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        page.wait_for_timeout(100)


@pytest.fixture
def replay_and_console(recording: Path) -> Iterator[tuple[Watch, int]]:
    endpoint, watch_endpoint = free_tcp_endpoint(), free_tcp_endpoint()
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    # Paused until the browser plays it; 3 s recorded, replayed at 0.25; held at the end.
    replay = _start(
        ["replay", str(recording), "--listen", endpoint, "--speed", "0.25", "--paused", "--hold"]
    )
    watch: Watch | None = None
    console: subprocess.Popen[str] | None = None
    try:
        watch = Watch(endpoint, watch_endpoint)
        w = watch
        w.wait("the replay status", lambda: w.status is not None)
        console = _start(
            [
                "console",
                "--replay",
                "--connect",
                endpoint,
                "--connect",
                watch_endpoint,
                "--port",
                str(port),
            ]  # fmt: skip
        )
        yield watch, port
        assert console.poll() is None, "the console exited"
    finally:
        codes = [_stop(console) if console is not None else 0, _stop(replay)]
        if watch is not None:
            watch.close()
    assert codes == [0, 0], f"console, replay exit codes: {codes}"


def test_console_shows_a_replay_plays_and_pauses_it_and_sends_no_command(
    replay_and_console: tuple[Watch, int], open_page: Callable[..., Any]
) -> None:
    w, port = replay_and_console
    page = open_page(viewport={"width": 1200, "height": 900})
    scene = SceneFrames().attach(page)
    deadline = time.monotonic() + 30.0
    while True:  # the console's web server takes a moment to come up
        try:
            page.goto(console_url(port))
            break
        except sync_api.Error:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)
    page.get_by_text("REPLAY", exact=False).first.wait_for(timeout=ACTION_TIMEOUT_MS)
    assert page.get_by_text("A recording, not the robot", exact=False).first.is_visible()
    # The robot and the panel, from the replay's answer to the description query.
    _wait_page(
        page, "the robot's bodies", lambda: len(scene.names("/robot/", "FrameMessage")) >= 10
    )
    assert scene.names("/robot/", "BoxMessage") and scene.names("/robot/", "CylinderMessage")
    _wait_page(page, "the panel", lambda: bool(scene.names("/surfaces/", "MeshMessage")))
    page.get_by_text("Connection: replay paused", exact=False).first.wait_for(
        timeout=ACTION_TIMEOUT_MS
    )
    for name in ("Take control", "Approach (hold)", "Enable (hold)"):
        button = page.get_by_role("button", name=name)
        assert button.is_disabled(), f"{name} is enabled during a replay"
    # No message may disable a stop: a replay status can come from any peer.
    assert page.get_by_role("button", name="E-STOP").is_enabled()

    # Try anyway: clicks and a held Enable must not produce a command.
    press(page, "Take control")
    press(page, "Approach (hold)")
    enable = page.get_by_role("button", name="Enable (hold)")
    box = enable.bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    time.sleep(0.5)
    page.mouse.up()

    assert w.status.paused
    press(page, "Play", force=False)
    w.wait("a playing replay", lambda: not w.status.paused and w.status.position > 0.6)
    _wait_page(  # the states pose the robot
        page, "robot poses", lambda: bool(scene.names("/robot/", "SetPositionMessage"))
    )
    press(page, "Pause", force=False)
    w.wait("the replay paused", lambda: w.status.paused)
    page.get_by_role("button", name="Play").wait_for(timeout=ACTION_TIMEOUT_MS)
    with w.lock:
        paused_at = w.status.position
    time.sleep(0.5)
    with w.lock:
        assert w.status.paused and w.status.position == paused_at
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "console_replay.png"))
    time.sleep(1.5)  # a lease renewal or round-trip probe would have gone out by now
    with w.lock:
        assert w.command_puts == [] and w.command_queries == []
        assert w.states > 0 and w.live_states == 0

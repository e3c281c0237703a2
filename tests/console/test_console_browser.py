"""End to end: ``omnisurf demo`` in a subprocess, driven through Debian's chromium with
Playwright, checked through an independent Zenoh subscriber on the controller's state."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from bench.browser import CHROMIUM
from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url, hold_button, press
from transport.wire import codec, keys
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts"

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")


class StateWatch:
    """The newest ControllerState and ControllerStatus seen on the controller's keys."""

    def __init__(self, endpoint: str) -> None:
        self.state: Any = None
        self.status: Any = None
        self.modes: list[str] = []
        self._lock = threading.Lock()
        self.session = open_session(connect=[endpoint])
        self._subs = [
            self.session.declare_subscriber(keys.state("sim"), self._on_state),
            self.session.declare_subscriber(keys.status("sim"), self._on_status),
        ]

    def _on_state(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATE)
        if msg is not None:
            with self._lock:
                self.state = msg
                if not self.modes or self.modes[-1] != msg.mode:
                    self.modes.append(msg.mode)

    def _on_status(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATUS)
        if msg is not None:
            self.status = msg

    def poll(self, pred: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Whether ``pred()`` came to hold within ``timeout`` [s]."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if pred():
                    return True
            time.sleep(0.02)
        return False

    def wait(self, what: str, pred: Callable[[], bool], timeout: float = 10.0) -> None:
        """Waits until ``pred()`` holds, or fails naming ``what`` and the modes seen."""
        if self.poll(pred, timeout):
            return
        pytest.fail(f"timed out waiting for {what}; modes seen: {self.modes}")

    def close(self) -> None:
        """Undeclares and closes the session."""
        for sub in self._subs:
            sub.undeclare()
        self.session.close()


def _start_demo(port: int) -> tuple[subprocess.Popen[str], str]:
    demo = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "demo", "--no-browser", "--port", str(port)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 120.0  # a loaded machine imports slowly
    assert demo.stdout is not None
    while time.monotonic() < deadline:
        line = demo.stdout.readline()
        if not line:
            break
        found = re.search(r"controller on (tcp/[0-9.]+:\d+)", line)
        if found:
            threading.Thread(target=demo.stdout.read, daemon=True).start()  # keep draining
            return demo, found.group(1)
    demo.kill()
    pytest.fail("omnisurf demo did not print its URL")


def _stop_demo(demo: subprocess.Popen[str]) -> int | None:
    if demo.poll() is None:
        demo.send_signal(signal.SIGINT)
        try:
            return demo.wait(15.0)
        except subprocess.TimeoutExpired:
            demo.kill()
            demo.wait()
            return None
    return demo.returncode


def test_console_drives_the_controller_from_a_browser(open_page: Callable[..., Any]) -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    demo, endpoint = _start_demo(port)
    watch: StateWatch | None = None
    try:
        watch = StateWatch(endpoint)
        w = watch
        w.wait("the first state", lambda: w.state is not None, timeout=60.0)
        page = open_page(viewport={"width": 1200, "height": 800})
        page.goto(console_url(port))
        estop = page.get_by_role("button", name="E-STOP")
        estop.wait_for(timeout=ACTION_TIMEOUT_MS)
        for label in ("Tool x [m/s]", "Tool y [m/s]", "Base x [m/s]", "Base y [m/s]"):
            assert page.get_by_text(label, exact=True).is_visible(), label
        assert page.get_by_text("Base yaw [rad/s]", exact=True).is_visible()
        page.get_by_text("connected", exact=False).first.wait_for(timeout=ACTION_TIMEOUT_MS)

        press(page, "Take control")
        w.wait("the lease", lambda: bool(w.status and w.status.lease_holder), timeout=30.0)

        # Hold-to-run: the approach goes on while its button is held.
        hold_button(page, "Approach (hold)", "mode approach", lambda: "approach" in w.modes)

        sliders = page.get_by_role("slider")
        base_x = sliders.nth(2)  # tool x, tool y, base x, base y, yaw
        base_x.focus()
        for _ in range(5):
            page.keyboard.press("ArrowRight")
        hold_button(
            page,
            "Enable (hold)",
            "a non-zero operator base command",
            lambda: abs(w.state.operator_base_command.linear.x) > 1e-3,
        )
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "console.png"))

        estop.click(force=True)
        w.wait("mode stopped", lambda: w.state.mode == "stopped", timeout=30.0)
    finally:
        if watch is not None:
            watch.close()
        code = _stop_demo(demo)
    assert code == 0, f"omnisurf demo exited with {code}"

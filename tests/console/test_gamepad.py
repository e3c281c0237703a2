"""The gamepad: js_event records from a FIFO standing in for /dev/input/js0, mapped to operator
commands with the deadman on a button."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import pytest

from console.gamepad import (
    EVENT,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    GamepadDriver,
    GamepadMapping,
    GamepadReader,
    Snapshot,
    pad_command,
)


def _event(kind: int, number: int, value: int) -> bytes:
    return EVENT.pack(int(time.monotonic() * 1000) & 0xFFFFFFFF, value, kind, number)


def _wait(what: str, pred: Callable[[], bool], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.005)
    pytest.fail(f"timed out waiting for {what}")


class FakeLink:
    """Records what the driver sends."""

    def __init__(self) -> None:
        self.sent: list[tuple[tuple[float, float], tuple[float, float, float], bool]] = []
        self.modes: list[str] = []

    def send_operator(self, tool_xy, base, enable):  # noqa: ANN001
        self.sent.append((tool_xy, base, enable))

    def mode(self, request, timeout=2.0):  # noqa: ANN001
        self.modes.append(request)


class Feeder:
    """The writing end of the FIFO, held open so the reader sees no end of file until
    ``close`` (the pad unplugged)."""

    def __init__(self, path: str) -> None:
        self.fd: int | None = os.open(path, os.O_RDWR)

    def write(self, data: bytes) -> None:
        assert self.fd is not None
        os.write(self.fd, data)

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "js0"
    os.mkfifo(path)
    feeder = Feeder(str(path))
    yield str(path), feeder
    feeder.close()


def test_reader_decodes_js_events_from_a_device_file(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    try:
        writer.write(_event(JS_EVENT_AXIS | JS_EVENT_INIT, 1, 0))  # initial state
        writer.write(_event(JS_EVENT_AXIS, 1, -32767) + _event(JS_EVENT_BUTTON, 5, 1))
        writer.write(_event(JS_EVENT_AXIS, 3, 16384)[:5])  # a record split across reads
        writer.write(_event(JS_EVENT_AXIS, 3, 16384)[5:])
        _wait("four records", lambda: reader.events == 4)
        snap = reader.snapshot()
        assert snap.connected
        assert snap.axes == {1: -1.0, 3: pytest.approx(0.5, abs=1e-4)}
        assert snap.buttons == {5: True}
    finally:
        reader.stop()


def test_deadman_gates_the_command_and_axes_map_to_tool_and_base():
    m = GamepadMapping()
    axes = {1: -1.0, 0: 0.5, 4: -0.5, 3: 0.02, 2: 1.0, 5: -1.0}  # 3 inside the dead zone
    released = pad_command(Snapshot(axes, {}, True), m)
    assert not released.enable and released.tool == (0.0, 0.0) and released.base == (0, 0, 0)
    held = pad_command(Snapshot(axes, {m.deadman: True}, True), m)
    assert held.enable
    assert held.tool == pytest.approx((0.1, -0.05))  # stick up = tool +x at full speed
    assert held.base == pytest.approx((0.1, 0.0, 0.3))  # LT pulled: yaw left at full rate
    gone = pad_command(Snapshot(axes, {m.deadman: True}, False), m)
    assert not gone.enable  # a disconnected pad never enables


def test_driver_streams_while_held_then_releases_once_and_on_unplug(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink()
    driver = GamepadDriver(reader, link)
    try:
        writer.write(_event(JS_EVENT_AXIS, 4, -32767) + _event(JS_EVENT_BUTTON, 5, 1))
        _wait("deadman", lambda: reader.snapshot().buttons.get(5, False))
        for _ in range(3):
            driver.tick()
        assert [s[2] for s in link.sent] == [True, True, True]
        assert link.sent[-1][1] == pytest.approx((0.2, 0.0, 0.0))
        writer.write(_event(JS_EVENT_BUTTON, 5, 0))
        _wait("release", lambda: not reader.snapshot().buttons[5])
        driver.tick()
        driver.tick()
        assert link.sent[3:] == [((0.0, 0.0), (0.0, 0.0, 0.0), False)]  # one release only
        # Held again, then the device goes away: one release, nothing after.
        writer.write(_event(JS_EVENT_BUTTON, 5, 1) + _event(JS_EVENT_BUTTON, 1, 1))
        _wait("deadman again", lambda: reader.snapshot().buttons.get(1, False))
        driver.tick()
        assert link.modes == ["estop"]  # B pressed: E-stop, once per press
        driver.tick()
        assert link.modes == ["estop"]
        writer.close()
        _wait("disconnect", lambda: not reader.snapshot().connected)
        n = len(link.sent)
        driver.tick()
        driver.tick()
        assert link.sent[n:] == [((0.0, 0.0), (0.0, 0.0, 0.0), False)]
    finally:
        reader.stop()

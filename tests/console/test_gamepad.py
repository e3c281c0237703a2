"""The gamepad: js_event records from a FIFO standing in for /dev/input/js0, mapped to operator
commands with the deadman on a button."""

from __future__ import annotations

import os
import threading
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
from console.link import Reply
from tests.waits import wait_until


def _event(kind: int, number: int, value: int) -> bytes:
    return EVENT.pack(int(time.monotonic() * 1000) & 0xFFFFFFFF, value, kind, number)


def _wait(what: str, pred: Callable[[], bool], timeout: float = 5.0) -> None:
    wait_until(what, pred, timeout, poll=0.005)


class FakeLink:
    """Records what the driver sends; mode requests are answered from ``replies`` (True:
    accepted) while it lasts, accepted after, each once ``gate`` is set."""

    def __init__(self, replies: list[bool] | None = None) -> None:
        self.sent: list[tuple[tuple[float, float], tuple[float, float, float], bool]] = []
        self.modes: list[str] = []
        self.commands_off = ""
        self.replies = list(replies or [])
        self.gate = threading.Event()
        self.gate.set()
        self.answered = 0  # mode requests that returned

    def send_operator(self, tool_xy, base, enable):  # noqa: ANN001
        self.sent.append((tool_xy, base, enable))

    def mode(self, request, timeout=2.0):  # noqa: ANN001
        self.modes.append(request)
        self.gate.wait(10.0)
        ok = self.replies.pop(0) if self.replies else True
        self.answered += 1
        return Reply(ok, "" if ok else "refused", None, 0.0)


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
        driver.tick()  # the deadman up: pressing it now streams
        assert link.sent == []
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
        _wait("the E-stop accepted", lambda: driver.estops_accepted == 1)
        driver.tick()
        assert link.modes == ["estop"] and not driver.estop_retrying  # once per press
        writer.close()
        _wait("disconnect", lambda: not reader.snapshot().connected)
        n = len(link.sent)
        driver.tick()
        driver.tick()
        assert link.sent[n:] == [((0.0, 0.0), (0.0, 0.0, 0.0), False)]
    finally:
        reader.stop()


def _press(reader: GamepadReader, writer: Feeder, button: int, down: bool) -> None:
    writer.write(_event(JS_EVENT_BUTTON, button, int(down)))
    _wait(f"button {button} down={down}", lambda: reader.snapshot().buttons.get(button) == down)


def test_a_deadman_held_at_start_streams_only_after_a_release(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink()
    driver = GamepadDriver(reader, link)
    try:
        _press(reader, writer, 5, True)  # held before the console's first tick
        for _ in range(3):
            driver.tick()
        assert link.sent == [] and not driver.enabled
        _press(reader, writer, 5, False)
        driver.tick()
        _press(reader, writer, 5, True)
        driver.tick()
        assert [s[2] for s in link.sent] == [True]
    finally:
        reader.stop()


def test_a_deadman_held_through_commands_off_needs_a_release_when_they_come_back(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink()
    driver = GamepadDriver(reader, link)
    try:
        driver.tick()
        _press(reader, writer, 5, True)
        driver.tick()
        assert [s[2] for s in link.sent] == [True]
        link.commands_off = "replay: commands are off"
        driver.tick()
        driver.tick()
        assert [s[2] for s in link.sent] == [True, False]  # one release, then nothing
        _press(reader, writer, 5, False)  # let go and pressed again during the replay
        driver.tick()
        _press(reader, writer, 5, True)
        driver.tick()
        link.commands_off = ""  # the replay is gone, the deadman still held
        for _ in range(3):
            driver.tick()
        assert [s[2] for s in link.sent] == [True, False]
        _press(reader, writer, 5, False)
        driver.tick()
        _press(reader, writer, 5, True)
        driver.tick()
        assert [s[2] for s in link.sent] == [True, False, True]
    finally:
        reader.stop()


def test_estop_is_sent_off_the_loop_and_again_while_held_until_accepted(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink(replies=[False, False, True])
    link.gate.clear()  # the controller has not answered yet
    driver = GamepadDriver(reader, link)
    try:
        _press(reader, writer, 1, True)
        driver.tick()  # returns while the request waits for its answer
        _wait("the request sent", lambda: link.modes == ["estop"])
        assert link.answered == 0 and driver.estop_retrying
        driver.tick()  # the loop goes on meanwhile; still one press
        link.gate.set()
        _wait("the E-stop accepted", lambda: driver.estops_accepted == 1)
        assert link.modes == ["estop"] * 3  # refused twice, sent again while held
        _wait("the retry over", lambda: not driver.estop_retrying)
        assert link.modes == ["estop"] * 3
    finally:
        reader.stop()


def test_estop_refused_after_the_button_is_let_go_is_not_sent_again(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink(replies=[False])
    link.gate.clear()
    driver = GamepadDriver(reader, link)
    try:
        _press(reader, writer, 1, True)
        driver.tick()
        _wait("the request sent", lambda: link.modes == ["estop"])
        _press(reader, writer, 1, False)
        driver.tick()
        link.gate.set()  # refused, the button already up
        _wait("the retry over", lambda: not driver.estop_retrying)
        assert link.modes == ["estop"] and driver.estops_accepted == 0
        _press(reader, writer, 1, True)  # a new press sends again
        driver.tick()
        _wait("the E-stop accepted", lambda: driver.estops_accepted == 1)
        assert link.modes == ["estop", "estop"]
    finally:
        reader.stop()


def test_stopping_the_reader_releases_a_held_deadman_once(fifo):
    path, writer = fifo
    reader = GamepadReader(path).start()
    link = FakeLink()
    driver = GamepadDriver(reader, link)
    driver.tick()
    _press(reader, writer, 5, True)
    driver.tick()
    reader.stop()  # the console shuts down (ConsoleApp.run stops the reader)
    assert [s[2] for s in link.sent] == [True, False]
    driver.tick()
    driver.close()
    assert [s[2] for s in link.sent] == [True, False]  # nothing streams after


def test_stopping_the_reader_sends_nothing_when_the_deadman_is_up(fifo):
    path, _ = fifo
    reader = GamepadReader(path).start()
    link = FakeLink()
    driver = GamepadDriver(reader, link)
    driver.tick()
    reader.stop()
    assert link.sent == []

"""One commanding tab (``console.command_seat``) and the Reset confirmation, in Debian's chromium
(Playwright): two tabs of one browser on one console whose link is a fake that records every
command, so what reaches the controller is seen command by command."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterator
from types import SimpleNamespace
from typing import Any

import pytest

from bench.browser import CHROMIUM
from console.controls import Controls
from console.link import Reply
from console.security import secure_viser_server
from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url, press
from tests.waits import wait_until
from transport.wire.session import free_tcp_endpoint

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)

PAGE_WAIT = ACTION_TIMEOUT_MS  # [ms] a page on a loaded machine renders the GUI in software


class FakeLink:
    """What ``Controls`` needs of a ``ControllerLink``; records every command it is given."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.sent: list[tuple[tuple[float, float], tuple[float, float, float], bool]] = []
        self.modes: list[str] = []
        self.leases: list[str] = []
        self.holding = False
        self.commands_off = ""
        self.events: list[str] = []
        self.event_count = 0
        self.state = SimpleNamespace(
            mode="stopped", fault="force_limit", press_force=0.0, force_setpoint=10.0, flags=[]
        )
        self.status = SimpleNamespace(
            lease_holder="",
            safety_mode="NORMAL",
            robot_mode="RUNNING",
            robot_fault="none",
            robot_fault_reason="",
            recording_error="",
        )

    def send_operator(self, tool_xy: Any, base: Any, enable: bool) -> None:
        with self.lock:
            self.sent.append((tool_xy, base, enable))

    def mode(self, request: str, timeout: float = 2.0) -> Reply:
        with self.lock:
            self.modes.append(request)
        return Reply(True, "", None, 0.001)

    def lease(self, action: str, timeout: float = 2.0) -> Reply:
        with self.lock:
            self.leases.append(action)
        self.holding = action == "acquire"
        return Reply(True, "", None, 0.001)

    def connection(self) -> str:
        return "connected"

    def round_trip(self) -> None:
        return None

    def commands(self) -> list[tuple[tuple[float, float], tuple[float, float, float], bool]]:
        with self.lock:
            return list(self.sent)

    def moves(self) -> list[tuple[tuple[float, float], tuple[float, float, float], bool]]:
        """The commands with the deadman held (the rest are releases and the hands-off
        heartbeat, ``console.controls``)."""
        return [c for c in self.commands() if c[2]]


def _wait(what: str, pred: Callable[[], bool], timeout: float = 20.0) -> None:
    wait_until(what, pred, timeout, poll=0.02)


@pytest.fixture
def console() -> Iterator[tuple[Controls, FakeLink, int]]:
    """A console on loopback with the fake link, its release watch and status refresh running."""
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    server = secure_viser_server("127.0.0.1", port, label="test")
    link = FakeLink()
    controls = Controls(server, link)  # type: ignore[arg-type]
    stop = threading.Event()

    def loop() -> None:
        next_status = 0.0
        while not stop.wait(0.025):
            controls.watch_release()
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + 0.2
                controls.refresh()

    runner = threading.Thread(target=loop, name="test-console-loop", daemon=True)
    runner.start()
    yield controls, link, port
    stop.set()
    runner.join(5.0)
    server.stop()


@pytest.fixture
def tabs(console: tuple[Controls, FakeLink, int], browser: Any) -> Iterator[tuple[Any, Any]]:
    """Two tabs (pages of one browser context) on the console, each showing its GUI."""
    port = console[2]
    context = browser.new_context(viewport={"width": 1200, "height": 1000})
    context.set_default_timeout(ACTION_TIMEOUT_MS)
    try:
        pages = []
        for _ in range(2):  # one after the other: each connects while it has the focus
            page = context.new_page()
            page.goto(console_url(port))
            page.get_by_role("button", name="E-STOP").wait_for(timeout=PAGE_WAIT)
            pages.append(page)
        yield pages[0], pages[1]
    finally:
        context.close()


def _text(page: Any, text: str) -> None:
    page.get_by_text(text, exact=False).first.wait_for(timeout=PAGE_WAIT)


def _nudge(page: Any, nth: int, key: str, presses: int) -> None:
    slider = page.get_by_role("slider").nth(nth)  # tool x, tool y, base x, base y, yaw
    slider.focus()
    for _ in range(presses):
        page.keyboard.press(key)


def _value_shown(page: Any, nth: int) -> float:
    return float(page.get_by_role("slider").nth(nth).get_attribute("aria-valuenow"))


def _is(sent: Any, tool: tuple[float, float], enable: bool) -> bool:
    """Whether a recorded command is ``tool`` [m/s], no base motion, and ``enable``."""
    (x, y), base, on = sent
    return (
        abs(x - tool[0]) < 1e-9 and abs(y - tool[1]) < 1e-9 and base == (0, 0, 0) and on == enable
    )


def _press(page: Any, name: str) -> None:
    button = page.get_by_role("button", name=name, exact=True)
    button.scroll_into_view_if_needed()
    box = button.bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()


def test_a_second_tab_cannot_move_the_robot_while_the_first_commands_and_take_over_works(
    console: tuple[Controls, FakeLink, int], tabs: tuple[Any, Any]
) -> None:
    controls, link, _ = console
    seat = controls.seat
    a, b = tabs
    _text(a, "no tab yet")

    # A presses Take control first: A commands, B watches and is offered Take over.
    press(a, "Take control")
    _wait("the lease request", lambda: link.leases == ["acquire"])
    _text(a, "this tab commands")
    _text(b, "another tab commands")
    assert b.get_by_role("button", name="Take over").is_visible()
    assert a.get_by_role("button", name="Take over").count() == 0

    # A sets tool x to 0.05 m/s; B's move of the same slider is put back, in B's tab too.
    _nudge(a, 0, "ArrowRight", 10)
    _wait("A's slider at the console", lambda: abs(controls.tool_x.value - 0.05) < 1e-9)
    _nudge(b, 0, "ArrowLeft", 20)
    _wait("B's moves dropped", lambda: seat.refused >= 1)
    b.wait_for_function(
        "el => Math.abs(parseFloat(el.getAttribute('aria-valuenow')) - 0.05) < 1e-6",
        arg=b.get_by_role("slider").nth(0).element_handle(),
        timeout=PAGE_WAIT,
    )
    assert abs(controls.tool_x.value - 0.05) < 1e-9

    # B holds Enable, presses a mode button and the lease button: nothing moves (the hands-off
    # heartbeat of A's lease goes on).
    ignored = seat.ignored
    _press(b, "Enable (hold)")
    try:
        _wait("B's hold ticks ignored", lambda: seat.ignored >= ignored + 10)
    finally:
        b.mouse.up()
    held = seat.ignored
    _press(b, "Approach (hold)")  # hold-to-run: a press is a hold, its ticks ignored too
    try:
        _wait("B's approach hold ignored", lambda: seat.ignored >= held + 3)
    finally:
        b.mouse.up()
    press(b, "Release")
    _wait("B's presses ignored", lambda: seat.ignored >= held + 4)
    assert link.moves() == [] and link.modes == [] and link.leases == ["acquire"]
    assert link.commands(), "no hands-off heartbeat while A holds the lease"
    assert all(_is(c, (0.0, 0.0), False) for c in link.commands())
    # E-STOP works from every tab.
    press(b, "E-STOP")
    _wait("B's E-STOP", lambda: link.modes == ["estop"])

    # A holds Enable: its slider's values go out. While it holds, B takes over: the motion is
    # stopped first, then A's hold ticks are ignored.
    before = len(link.commands())

    def stopped_after_a_move() -> bool:
        c = link.commands()[before:]
        first = next((i for i, s in enumerate(c) if s[2]), None)
        return first is not None and any(not s[2] for s in c[first:])

    _press(a, "Enable (hold)")
    try:
        _wait("A's commands", lambda: len(link.moves()) >= 5)
        press(b, "Take over")
        _wait("the stop of the take-over", stopped_after_a_move)
        ignored = seat.ignored
        _wait("A's hold ticks ignored", lambda: seat.ignored >= ignored + 5)
    finally:
        a.mouse.up()
    sent = link.commands()
    first = next(i for i in range(before, len(sent)) if sent[i][2])  # heartbeats before it
    stop = next(i for i in range(first, len(sent)) if not sent[i][2])
    assert all(_is(s, (0.05, 0.0), True) for s in sent[first:stop]), sent[first:stop]
    assert _is(sent[stop], (0.0, 0.0), False), sent[stop:]
    assert not any(s[2] for s in sent[stop:]), "a move of A after the take-over"
    assert seat.commander is not None
    _text(b, "this tab commands")
    _text(a, "another tab commands")
    assert controls.tool_x.value == 0.0  # the take-over put the sliders back to zero

    # B commands now: its slider and its Enable.
    _nudge(b, 1, "ArrowLeft", 4)
    _wait("B's slider at the console", lambda: abs(controls.tool_y.value + 0.02) < 1e-9)
    # A watches B's slider (before B's hold: its release puts the sliders back to zero).
    _wait("A's tab showing B's slider", lambda: abs(_value_shown(a, 1) + 0.02) < 1e-6)
    moved = len(link.moves())
    _press(b, "Enable (hold)")
    try:
        _wait("B's commands", lambda: len(link.moves()) >= moved + 3)
    finally:
        b.mouse.up()
    _wait("B's release", lambda: not link.commands()[-1][2])
    after = link.moves()[moved:]
    assert after and all(_is(s, (0.0, -0.02), True) for s in after), after


def test_reset_asks_the_tab_to_confirm_showing_the_latched_cause(
    console: tuple[Controls, FakeLink, int], tabs: tuple[Any, Any]
) -> None:
    controls, link, _ = console
    a, b = tabs
    press(a, "Reset", exact=True)  # A claims the seat
    a.get_by_text("Reset the controller?").wait_for(timeout=PAGE_WAIT)
    _text(a, "controller fault force_limit (mode stopped)")
    assert b.get_by_text("Reset the controller?").count() == 0  # only the tab that asked
    press(a, "Cancel", force=False)
    a.get_by_text("Reset the controller?").wait_for(state="detached", timeout=PAGE_WAIT)
    assert link.modes == []

    ignored = controls.seat.ignored
    press(b, "Reset", exact=True)  # B watches: no dialog
    _wait("B's Reset ignored", lambda: controls.seat.ignored > ignored)
    assert b.get_by_text("Reset the controller?").count() == 0

    press(a, "Reset", exact=True)
    press(a, "Confirm reset", force=False)
    _wait("the reset", lambda: link.modes == ["reset"])
    a.get_by_text("Reset the controller?").wait_for(state="detached", timeout=PAGE_WAIT)

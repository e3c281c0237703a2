"""The Trajectory panel: its parameters → TrajectoryRequest mapping and bounds against the
controller's own checks, and Teleop/Auto against a real simulated controller
(``omnisurf controller --target sim`` in a subprocess) with a real ConsoleApp; the button's
callback is called directly (no browser)."""

from __future__ import annotations

import math
import subprocess
import threading
from collections.abc import Iterator

import pytest

from console.app import ConsoleApp
from console.demo import controller_command, stop_child
from console.replay_panel import COMMANDS_OFF
from console.trajectory_panel import (
    RASTER_BOUNDS,
    SPEED,
    SPIRAL_BOUNDS,
    Bound,
    TrajectoryChoice,
    verdict_of,
)
from controller.raster import Raster
from controller.spiral import Spiral
from tests.waits import wait_until
from transport.service import operator_requests
from transport.wire import codec
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.operator_messages import trajectory_request_msg as trajectory_request
from transport.wire.session import free_tcp_endpoint

RASTER = TrajectoryChoice(
    "raster",
    0.04,
    {"width": 0.25, "step_over": 0.02, "passes": 5, "start_direction": "-y"},
)
SPIRAL = TrajectoryChoice("spiral", 0.03, {"pitch": 0.02, "outer_radius": 0.06, "direction": "cw"})


def _trajectory(choice: TrajectoryChoice) -> Raster | Spiral:
    """What the controller builds from the panel's request, through the wire format."""
    msg = trajectory_request(
        choice.kind, choice.speed, stamp=1.0, seq=1, console_id="c1", **choice.fields
    )
    decoded = codec.decode(codec.encode(msg), t.TRAJECTORY_REQUEST)
    return operator_requests.msg_to_trajectory(decoded)


def _with(choice: TrajectoryChoice, field: str, value: float) -> TrajectoryChoice:
    if field == "speed":
        return TrajectoryChoice(choice.kind, value, choice.fields)
    return TrajectoryChoice(choice.kind, choice.speed, {**choice.fields, field: value})


# --- the mapping and the bounds (no network) ----------------------------------------------------


def test_raster_choice_becomes_the_raster_the_controller_runs() -> None:
    traj = _trajectory(RASTER)
    assert isinstance(traj, Raster)
    p = traj.params
    assert (p.width, p.step_over, p.passes, p.speed, p.start_direction) == (
        0.25,
        0.02,
        5,
        0.04,
        "-y",
    )
    assert RASTER.length() == pytest.approx(traj.length, abs=1e-12)  # 5 * 0.25 + 4 * 0.02
    assert RASTER.duration() == pytest.approx(traj.duration, abs=1e-9)
    assert traj.length == pytest.approx(1.33)


def test_spiral_choice_becomes_the_spiral_the_controller_runs() -> None:
    traj = _trajectory(SPIRAL)
    assert isinstance(traj, Spiral)
    p = traj.params
    assert (p.pitch, p.outer_radius, p.speed, p.direction) == (0.02, 0.06, 0.03, "cw")
    assert SPIRAL.length() == pytest.approx(traj.length, rel=1e-12)
    assert SPIRAL.duration() == pytest.approx(traj.duration, rel=1e-12)
    # three turns of 2 cm: about the length of three circles of the mean radius
    assert traj.length == pytest.approx(math.pi * 0.06 * 3, rel=0.02)


def test_unused_fields_of_the_request_are_zero_or_empty() -> None:
    msg = trajectory_request("spiral", 0.03, stamp=1.0, seq=7, console_id="c1", **SPIRAL.fields)
    assert (msg.width, msg.step_over, msg.passes, msg.start_direction) == (0.0, 0.0, 0, "")
    assert (msg.kind, msg.seq, msg.console_id, msg.direction) == ("spiral", 7, "c1", "cw")
    with pytest.raises(TypeError, match="radius"):
        trajectory_request("spiral", 0.03, stamp=1.0, seq=1, console_id="c1", radius=0.1)


@pytest.mark.parametrize(
    ("choice", "bound"),
    [(RASTER, b) for b in (*RASTER_BOUNDS, SPEED)] + [(SPIRAL, b) for b in (*SPIRAL_BOUNDS, SPEED)],
    ids=lambda x: x.field if isinstance(x, Bound) else x.kind,
)
def test_input_bounds_are_the_controllers_ranges(choice: TrajectoryChoice, bound: Bound) -> None:
    """The input's min and max are accepted by the controller; a step beyond either end and the
    excluded lower end are refused, with a reason naming the field."""
    for value in (bound.gui_min, bound.high, bound.initial):
        assert bound.allows(value)
        _trajectory(_with(choice, bound.field, value))
    outside = [bound.high + bound.step, bound.gui_min - bound.step]
    for value in outside:
        assert not bound.allows(value)
        with pytest.raises(CodecError, match=f"{choice.kind}.{bound.field} = "):
            _trajectory(_with(choice, bound.field, value))
    assert bound.allows(bound.low) is not bound.low_open


def test_out_of_range_fields_are_named() -> None:
    assert RASTER.out_of_range() == [] and SPIRAL.out_of_range() == []
    assert _with(SPIRAL, "pitch", 0.6).out_of_range() == ["pitch"]
    assert _with(RASTER, "speed", 0.0).out_of_range() == ["speed"]
    assert math.isnan(_with(SPIRAL, "pitch", 0.0).length())


def test_verdicts_are_told_apart_by_console() -> None:
    me, other = "console-1", "console-2"
    assert verdict_of(f"[info] trajectory set by console {me!r}: spiral", me) == (True, "")
    assert verdict_of(f"[info] trajectory set by console {other!r}: spiral", me) is None
    ranged = "trajectory refused: spiral.pitch = 0.6 m is not allowed: must be in (0, 0.5]"
    assert verdict_of(f"[warn] {ranged} (console {me!r})", me) == (False, ranged[20:])
    assert verdict_of(f"[warn] {ranged} (console {other!r})", me) is None
    lease = "does not hold the lease: held by console {!r} (heard from 0.10 s ago)"
    mine = f"console {me!r} " + lease.format(other)
    assert verdict_of(f"[warn] trajectory refused: {mine}", me) == (False, mine)
    theirs = f"console {other!r} " + lease.format(me)  # names this console as the holder
    assert verdict_of(f"[warn] trajectory refused: {theirs}", me) is None
    assert verdict_of("[warn] trajectory refused: decode: bad CDR", me) == (
        False,
        "decode: bad CDR",
    )
    assert verdict_of("[info] trajectory started (1.33 m, 33.2 s)", me) is None


# --- the panel in a console (no controller) ------------------------------------------------------


@pytest.fixture
def idle_app() -> Iterator[ConsoleApp]:
    """A console whose link is never opened."""
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([free_tcp_endpoint()], "sim", port=port, gamepad=None)
    try:
        yield app
    finally:
        app.server.stop()


def test_panel_shows_the_chosen_kinds_inputs_and_the_path(idle_app: ConsoleApp) -> None:
    panel = idle_app.trajectory
    assert panel.choice() == TrajectoryChoice(
        "raster", 0.05, {"width": 0.3, "step_over": 0.03, "passes": 8, "start_direction": "+x"}
    )
    assert panel.inputs["width"].visible and not panel.inputs["pitch"].visible
    assert "**Path:** 2.61 m, 52.2 s" in panel.summary.content  # 8 * 0.3 + 7 * 0.03 at 0.05
    panel.kind.value = "spiral"
    panel.inputs["pitch"].value = 0.02
    panel.inputs["outer_radius"].value = 0.06
    panel.direction.value = "cw"
    panel.speed.value = 0.03
    assert panel.choice() == SPIRAL
    assert panel.inputs["pitch"].visible and panel.direction.visible
    assert not panel.inputs["width"].visible and not panel.start_direction.visible
    assert f"**Path:** {SPIRAL.length():.2f} m, {SPIRAL.duration():.1f} s" in panel.summary.content
    panel.inputs["pitch"].value = 0.6
    assert "outside the controller's range: pitch" in panel.summary.content


def test_a_replay_console_disables_the_panel_and_nothing_is_sent() -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([free_tcp_endpoint()], "sim", port=port, gamepad=None, replay=True)
    try:
        panel = app.trajectory
        handles = [panel.kind, panel.start_direction, panel.direction, panel.speed]
        handles += list(panel.inputs.values())
        assert all(h.disabled for h in handles)
        assert app.controls.teleop_auto.disabled and not app.controls.estop.disabled
        assert panel.send() == COMMANDS_OFF and COMMANDS_OFF in panel.summary.content
    finally:
        app.server.stop()


def test_a_live_console_has_the_panel_enabled(idle_app: ConsoleApp) -> None:
    panel = idle_app.trajectory
    assert idle_app.replay is None
    assert not any(h.disabled for h in [panel.kind, panel.speed, *panel.inputs.values()])


# --- against a real controller ------------------------------------------------------------------


def _hold(app: ConsoleApp, released: threading.Event) -> None:
    """Holds Enable (its on_hold callback at 20 Hz, the sliders at 0) until ``released``."""
    while not released.wait(0.05):
        app.controls._on_hold()


def _hold_approach(app: ConsoleApp, released: threading.Event) -> None:
    """Holds Approach (its on_hold callback at 20 Hz) until ``released``."""
    while not released.wait(0.05):
        app.controls._on_approach_hold()


@pytest.fixture(scope="module")
def app_in_contact() -> Iterator[ConsoleApp]:
    """A console holding the lease of a simulated controller whose tool is in contact
    (teleop)."""
    endpoint = free_tcp_endpoint()
    child = subprocess.Popen(controller_command(endpoint))
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([endpoint], "sim", port=port, gamepad=None)
    stop = threading.Event()
    runner = threading.Thread(target=app.run, args=(stop,), name="console-app", daemon=True)
    runner.start()
    link = app.link
    try:
        wait_until("the controller's state", lambda: link.state is not None, 30.0)
        wait_until("the lease", lambda: link.lease("acquire").ok, 30.0)
        # The approach is hold-to-run: the deadman held (zero velocities) until contact.
        released = threading.Event()
        holder = threading.Thread(target=_hold_approach, args=(app, released), daemon=True)
        holder.start()
        try:
            wait_until("contact (teleop)", lambda: link.state.mode == "teleop", 60.0)
        finally:
            released.set()
            holder.join(5.0)
        yield app
    finally:
        stop.set()
        runner.join(10.0)
        code = stop_child(child)
        assert code in (0, -2), f"the controller exited with {code}"


def test_out_of_range_spiral_is_refused_with_the_reason_and_auto_not_asked(
    app_in_contact: ConsoleApp,
) -> None:
    app, panel = app_in_contact, app_in_contact.trajectory
    panel.kind.value = "spiral"
    panel.inputs["pitch"].value = 0.6  # a browser need not keep to the input's max
    app.controls._toggle_auto()
    reason = "spiral.pitch = 0.6 m is not allowed: must be in (0, 0.5]"
    assert panel.result == f"**refused:** {reason}"
    assert reason in panel.summary.content
    assert app.controls.last_result == f"auto: not asked: {reason}"
    tick = app.link.state.tick
    wait_until("50 more ticks", lambda: app.link.state.tick > tick + 50, 5.0)
    assert app.link.state.mode == "teleop"


def test_spiral_from_the_panel_runs_in_auto(app_in_contact: ConsoleApp) -> None:
    app, panel, link = app_in_contact, app_in_contact.trajectory, app_in_contact.link
    panel.kind.value = "spiral"
    for name, value in SPIRAL.fields.items():
        handle = panel.direction if name == "direction" else panel.inputs[name]
        handle.value = value
    panel.speed.value = SPIRAL.speed
    assert link.state.mode == "teleop"
    seen = link.event_count
    app.controls._toggle_auto()
    started = f"trajectory started ({SPIRAL.length():.2f} m, {SPIRAL.duration():.1f} s)"
    assert panel.result == started, (panel.result, list(link.events))
    assert started in panel.summary.content
    assert any(f"trajectory set by console {link.console_id!r}: spiral" in e for e in link.events)
    assert link.wait_event("trajectory started", seen, timeout=0.0)
    wait_until("auto", lambda: link.state.mode == "auto", 5.0)
    # The path advances while the operator holds Enable (the deadman): hold it.
    holding = threading.Event()
    holder = threading.Thread(target=_hold, args=(app, holding), daemon=True)
    holder.start()
    try:
        wait_until("progress along the spiral", lambda: link.state.trajectory_progress > 0.01, 10.0)
    finally:
        holding.set()
        holder.join()
    assert app.controls.last_result.startswith("auto: accepted"), app.controls.last_result
    app.controls._toggle_auto()  # and back
    wait_until("teleop", lambda: link.state.mode == "teleop", 5.0)


def test_without_the_lease_the_refusal_is_shown(app_in_contact: ConsoleApp) -> None:
    panel, link = app_in_contact.trajectory, app_in_contact.link
    assert link.lease("release").ok
    try:
        panel.kind.value = "raster"
        assert panel.send() != ""
        assert panel.result.startswith(f"**refused:** console {link.console_id!r} does not hold")
    finally:
        assert link.lease("acquire").ok

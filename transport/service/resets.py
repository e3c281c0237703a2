"""The reset of a latched stop: who may ask (the presses of ``transport.service.stop_latch``) and
when it may take effect (the cause is gone).

A latched stop (an E-stop, a force over the limit, a robot fault) is reset by

- the console that pressed it, while it holds the lease (``from_console``: the lease's token is
  checked by the handler, the console's secret here), each console withdrawing its own presses;
- or on the controller's host (``locally``: ``omnisurf reset``, through the local control
  socket, which only the user running the controller can open), for every press at once, and
  only for the stop that was shown before the confirmation.

Either way a reset never takes effect while its cause holds: the protective retract after a fault
still running, the pressing force still over ``contact.force_limit``, the robot's fault still
present (the robot is asked last: it forgets its kept fault once it is gone).

The loop thread tells ``observe`` of each tick: the mode, the loop's latched fault and the
pressing force the checks read, and a fault that latched by itself (a force over the limit) is
pressed in the lease holder's name then.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from controller.loop import ControlLoop
from controller.modes import Mode, Request
from controller.tracker import StepResult
from transport.service.lease import Lease
from transport.service.robot_health import HealthSource
from transport.service.stop_latch import StopLatch, describe


class Resets:
    """The reset decisions of one service (thread-safe: Zenoh callbacks, the local control
    socket and the loop thread).

    Args:
        robot: the robot name (for the words of a refusal).
        controller_id: the controller's id (shown by ``omnisurf reset``).
        loop: the control loop, told to reset.
        lease: whose name a stop that latches by itself is pressed in.
        stops: the presses.
        robot_health: the robot that may still fault; None: none to ask (the simulated robot).
        stopping: true once the service shuts down.
        emit: publishes a ControllerEvent (text, level).
    """

    def __init__(
        self,
        robot: str,
        controller_id: str,
        loop: ControlLoop,
        lease: Lease,
        stops: StopLatch,
        robot_health: HealthSource | None,
        stopping: Callable[[], bool],
        emit: Callable[[str, str | None], None],
    ) -> None:
        self.robot, self.controller_id = robot, controller_id
        self.loop, self.lease, self.stops = loop, lease, stops
        self.robot_health = robot_health
        self._stopping, self._emit = stopping, emit
        self._lock = threading.Lock()  # one reset decision at a time
        self.mode = Mode.IDLE  # of the last tick
        self.fault = "none"  # the loop's latched fault of the last tick
        self.press_force = 0.0  # of the last tick [N]

    def observe(self, result: StepResult) -> None:
        """One tick's result (the loop thread)."""
        self.mode = result.mode
        self.press_force = float(result.diagnostics.press_force)
        fault = str(result.fault)
        if fault != self.fault and fault != "none":  # latched: an E-stop press explains it
            self.press_for_holder(f"fault {fault}", if_clear=True)
        self.fault = fault

    def press_for_holder(self, cause: str, if_clear: bool = False) -> None:
        """A stop that latched by itself, pressed in the name of the lease holder (the secret it
        gave at acquire), or of nobody; with ``if_clear`` only when nothing else is pressed."""
        holder, _ = self.lease.public()
        secret = self.lease.holder_secret()
        if if_clear:
            self.stops.press_if_clear(cause, secret, holder)
        else:
            self.stops.press(cause, secret, holder)

    def from_console(self, console_secret: str, who: str) -> str:
        """A reset from the lease holder (its token already checked) carrying ``console_secret``;
        ``who`` its display name. Returns "" when the loop was told to reset, else why not."""
        host = f"or on the controller's host: omnisurf reset --robot {self.robot}"
        with self._lock:
            mine, others = self.stops.split(console_secret)
            if others and not mine:
                return (
                    f"reset refused: console {who!r} did not press this stop: "
                    f"{describe(others)}; only the console that pressed it may reset it, "
                    f"holding the lease, {host}"
                )
            if others:
                self.stops.withdraw(console_secret)
                return (
                    f"reset refused: the stop of console {who!r} is withdrawn, but the stop "
                    f"still holds: {describe(others)}; each console resets its own, {host}"
                )
            if reason := self.cause():
                return reason
            self.stops.clear()
            self.loop.submit_request(Request.RESET)
            return ""

    def locally(self, generation: int) -> str:
        """A reset on the controller's host, confirmed for the stop shown as ``generation``
        (``status``). Returns "" when the loop was told to reset, else why not."""
        with self._lock:
            if self.stops.generation() != generation:
                return (
                    "reset refused: the stop changed since it was shown (now: "
                    f"{describe(self.stops.presses()) or 'nothing latched'}); look again"
                )
            presses = self.stops.presses()
            if not presses and self.mode is not Mode.STOPPED:
                return f"nothing to reset: no stop is latched (mode {self.mode})"
            if reason := self.cause():
                return reason
            self.stops.clear()
            self.loop.submit_request(Request.RESET)
        what = describe(presses) or self.fault
        self._emit(f"stop reset on the controller's host: {what}", "info")
        return ""

    def status(self) -> dict[str, Any]:
        """What ``omnisurf reset`` shows before it asks: the mode, the presses, the stop's
        generation and why a reset would be refused now ("" when it would not)."""
        with self._lock:
            presses = self.stops.presses()
            return {
                "robot": self.robot,
                "controller_id": self.controller_id,
                "mode": str(self.mode),
                "fault": self.fault,
                "latched": bool(presses) or self.mode is Mode.STOPPED,
                "causes": [f"{p.cause} (reset by {p.owner()})" for p in presses],
                "generation": self.stops.generation(),
                "refusal": self.cause(check_robot=False),
            }

    def cause(self, check_robot: bool = True) -> str:
        """Why a reset may not take effect now; "" when it may. ``check_robot`` also asks the
        robot, which forgets its kept fault when it is gone (so only just before a reset)."""
        if self._stopping():
            return "reset refused: the controller is shutting down"
        if self.mode is Mode.RETRACT and self.fault != "none":
            return (
                f"reset refused: the protective retract after {self.fault} still runs; reset "
                "once the mode is stopped"
            )
        limit = self.loop.tracker.params.contact.force_limit
        if self.press_force > limit:
            return (
                f"reset refused: the pressing force {self.press_force:.1f} N is still over the "
                f"limit {limit:.1f} N (contact.force_limit)"
            )
        source = self.robot_health
        if not check_robot or source is None or source.reset_fault():
            return ""
        h = source.health()
        return f"reset refused: the robot fault still holds ({h.fault_kind}: {h.fault_reason})"

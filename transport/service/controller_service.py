"""``ControllerService``: the control loop on Zenoh, as docs/protocol.md describes it.

Threads:

- the loop thread runs ``ControlLoop.run_realtime`` (500 Hz against the monotonic clock, the
  only place that paces); its tick callback only queues events and, every 10th tick, a state
  snapshot (``transport.service.robot_io``);
- the publisher thread builds, encodes and puts ``ControllerState`` and ``ControllerEvent``;
- the status thread puts ``ControllerStatus`` at 10 Hz, expires a silent lease holder and
  reports refused operator commands as warn events (at most once a second per reason class);
- Zenoh's own threads run the command callbacks (``transport.service.handlers``);
- with a recording, its converter and writer threads (``transport.service.recording``): the
  loop thread only queues a reference per tick.

Where the time goes: all these threads share one interpreter, so the loop thread is the largest
consumer and everything else is kept short and off it (the recording encodes through
``transport.wire.cdr_template`` for that reason). A tick in wall-clock mode costs more than the
same tick in lockstep even with no other thread in the process, because sleeping between ticks
leaves the caches and the core cold; and an operator command callback spends most of its time
waiting for the GIL, not running. docs/performance.md gives the measured per-thread shares and
tick times.

The liveliness token on ``alive`` is declared last in ``start`` (everything answers once it is
seen) and undeclared first in ``stop`` after the loop has ended. Before anything, ``start`` opens
the local control socket (``transport.service.local_control``), so a second controller of the
same robot on this host is refused before it publishes a thing; ``stop`` removes it last.

Resets. A latched stop (an E-stop, a force over the limit, a robot fault) is reset by the
console that pressed it while it holds the lease, or on this host (``omnisurf reset``), never
while its cause holds (``transport.service.resets``; the presses: ``transport.service
.stop_latch``).
"""

from __future__ import annotations

import logging
import os
import secrets
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from controller.loop import ControlLoop
from controller.modes import NEAR_SURFACE, Mode, Request
from controller.robot_io import Command, Feedback
from controller.tracker import StepResult
from transport.service import state_messages
from transport.service.handlers import CommandHandlers, ServiceContext
from transport.service.lease import DEFAULT_TIMEOUT, Lease
from transport.service.local_control import LocalControlServer
from transport.service.operator_gate import OperatorGate
from transport.service.recording import ServiceRecording
from transport.service.resets import Resets
from transport.service.robot_health import SIM_HEALTH, HealthSource, RobotFault, RobotHealth
from transport.service.robot_io import Event, Outbox, StatePublisher, StateSnapshot
from transport.service.status import StatusReporter
from transport.service.stop_latch import StopLatch
from transport.wire import codec, keys, qos, topics
from transport.wire import msgtypes as t

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class _StampedSnapshot(StateSnapshot):
    """A ``StateSnapshot`` plus the operator input in force: its console stamp as received and
    the controller clock of the first tick that used it [s] (0, 0: none applied yet)."""

    operator_sent_stamp: float = 0.0
    operator_applied_stamp: float = 0.0

    def message(self) -> Any:
        return state_messages.step_result_to_state_msg(
            self.feedback,
            self.result,
            T_odom_contact=self.T_odom_contact,
            force_setpoint=self.force_setpoint,
            operator_base_velocity=self.operator_base,
            tick=self.tick,
            operator_sent_stamp=self.operator_sent_stamp,
            operator_applied_stamp=self.operator_applied_stamp,
        )


class ControllerService:
    """Serves one control loop on one Zenoh session under ``omnisurf/<robot>/``.

    Args:
        loop: the control loop; its robot's feedback must be stamped with ``loop.clock`` (the
            deadman compares operator stamps with feedback stamps).
        session: an open Zenoh session; the caller closes it after ``stop``.
        robot: the robot name of the keys.
        mjcf: the robot description (MJCF text) for the description reply.
        scenario_toml: the scenario text for the description reply ("" on the real robot).
        target: ``sim`` or ``ros`` (reported in the status).
        lease_timeout: silence after which the lease holder loses it [s].
        state_decimation: publish the state every this many ticks (10: 50 Hz at 500 Hz).
        status_period: status period [s].
        robot_health: where the status reads the robot's fault and modes; None: the loop's
            robot if it reports them (``RosRobot``), else the simulated robot's NORMAL and
            RUNNING (``sim``) or nothing known (``ros``).
        recording: records the session (commands as received, every tick, what is published);
            the caller closes it after ``stop``. None: no recording.
        local_control: open the local control socket (``omnisurf reset`` on this host).
        runtime_dir: the socket's directory; None: ``local_control.runtime_dir()``.
    """

    def __init__(
        self,
        loop: ControlLoop,
        session: zenoh.Session,
        robot: str = "sim",
        *,
        mjcf: str = "",
        scenario_toml: str = "",
        target: str = "sim",
        lease_timeout: float = DEFAULT_TIMEOUT,
        state_decimation: int = 10,
        status_period: float = 0.1,
        robot_health: HealthSource | None = None,
        recording: ServiceRecording | None = None,
        local_control: bool = True,
        runtime_dir: Path | None = None,
    ) -> None:
        self.loop = loop
        self.session = session
        self.robot = keys.check_name("robot name", robot)
        self.clock = loop.clock
        self.controller_id = f"{robot}-{os.getpid()}-{secrets.token_hex(3)}"
        self.state_decimation = max(1, int(state_decimation))
        self.outbox = Outbox()
        self.gate = OperatorGate()
        self.lease = Lease(lease_timeout, self.clock, on_change=lambda s: self.emit(s, "info"))
        self.stops = StopLatch()
        self.mode = Mode.IDLE  # of the last tick
        self.loop_error: BaseException | None = None
        self.failed = threading.Event()  # the loop thread died
        # The operator input in force (loop thread only): its loop seq, console stamp as received
        # and the controller clock of the first tick that used it [s].
        self._op_seq = -1
        self._op_sent = 0.0
        self._op_applied = 0.0
        self._stopping = False
        self._stop_loop = threading.Event()
        self._started = False
        if robot_health is None and isinstance(loop.robot, HealthSource):
            robot_health = loop.robot
        self.robot_health = robot_health
        self.resets = Resets(
            self.robot,
            self.controller_id,
            loop,
            self.lease,
            self.stops,
            robot_health,
            lambda: self._stopping,
            self.emit,
        )
        self.local = (
            LocalControlServer(self.robot, self.resets, runtime_dir) if local_control else None
        )
        self.recording = recording
        if recording is not None:
            recording.recorder.on_error = lambda why: self.emit(
                f"fault: recording stopped: {why}; the controller goes on unrecorded", "fault"
            )
        ctx = ServiceContext(
            loop,
            self.robot,
            self.lease,
            self.gate,
            self.emit,
            lambda: self.mode,
            lambda: self._stopping,
            self.stops,
            self.resets.from_console,
            recording.command if recording is not None else None,
        )
        self.commands = CommandHandlers(ctx, mjcf, scenario_toml)
        self.status = StatusReporter(self, target, status_period)
        self._declared: list[Any] = []
        self._publishers: list[Any] = []
        self._token: Any = None
        self._loop_thread = threading.Thread(
            target=self._run_loop, name="omnisurf-control-loop", daemon=True
        )
        self.publisher: StatePublisher | None = None

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Declares every key, starts the threads, then the liveliness token."""
        if self._started:
            raise RuntimeError("ControllerService.start: already started")
        if self.local is not None:
            self.local.start()  # raises LocalControlError: another controller of this robot runs
        self._started = True
        s, r = self.session, self.robot
        state_pub = self._publisher(keys.state(r), t.CONTROLLER_STATE, qos.STATE)
        events_pub = self._publisher(keys.events(r), t.CONTROLLER_EVENT, qos.EVENTS)
        self.status.publisher = self._publisher(keys.status(r), t.CONTROLLER_STATUS, qos.STATUS)
        self.publisher = StatePublisher(self.outbox, state_pub, events_pub, self._recorded_put)
        self.publisher.start()
        h = self.commands
        self._declared += [
            s.declare_subscriber(keys.operator(r), _guarded(h.on_operator)),
            s.declare_subscriber(keys.trajectory(r), _guarded(h.on_trajectory)),
            s.declare_queryable(keys.mode(r), _guarded(h.on_mode), complete=True),
            s.declare_queryable(keys.params(r), _guarded(h.on_params), complete=True),
            s.declare_queryable(keys.lease(r), _guarded(h.on_lease), complete=True),
            s.declare_queryable(keys.description(r), _guarded(h.on_description), complete=True),
        ]
        self._loop_thread.start()
        self.status.start()
        self.emit(f"controller {self.controller_id} started ({self.status.target})", "info")
        self._token = s.liveliness().declare_token(keys.alive(r))

    def stop(self, retract_timeout: float = 3.0) -> None:
        """Retracts if near the surface (up to ``retract_timeout`` [s]), stops the loop, sends a
        zero command, publishes what is queued and undeclares everything (the session stays
        open: its owner closes it)."""
        if not self._started or self._stopping:
            return
        self._stopping = True
        if self._loop_thread.is_alive() and self.mode in NEAR_SURFACE | {Mode.RETRACT}:
            self._retract(retract_timeout)
        self._stop_loop.set()
        self._loop_thread.join(timeout=2.0)
        try:
            self.loop.robot.write(Command.zero())
        except Exception as exc:  # a robot that is gone cannot be stopped any further
            log.warning("controller service: final zero command failed: %s", exc)
        self.emit(f"controller {self.controller_id} stopped", "info")
        for entity in [self._token, *self._declared]:
            if entity is not None:
                _undeclare(entity)
        self.status.stop()
        self.outbox.close()
        if self.publisher is not None:
            self.publisher.join(timeout=2.0)
        for pub in self._publishers:
            _undeclare(pub)
        if self.local is not None:
            self.local.close()

    def health(self) -> RobotHealth:
        """The robot's fault (kept until a reset) and modes, as the status reports them."""
        if self.robot_health is not None:
            return self.robot_health.health()
        return SIM_HEALTH if self.status.target == "sim" else RobotHealth()

    def on_robot_fault(self, fault: RobotFault) -> None:
        """A robot fault (the robot has zeroed its commands): E-stops the loop and reports it
        (any thread; ``RosRobot.on_fault``). The stop is pressed in the lease holder's name."""
        self.resets.press_for_holder(f"robot fault ({fault.kind}): {fault.reason}")
        self.loop.submit_request(Request.ESTOP)
        self.emit(f"robot fault ({fault.kind}): {fault.reason}; commands zeroed, E-stop", "fault")

    def on_robot_clear(self, text: str) -> None:
        """The robot's command hold cleared (``RosRobot.on_clear``)."""
        self.emit(f"{text}; reset to continue", "info")

    def emit(self, text: str, level: str | None = None) -> None:
        """Publishes a ControllerEvent (from any thread)."""
        self.outbox.add_event(Event(text, self.clock(), level))

    # --- the loop thread ----------------------------------------------------------------------

    def _run_loop(self) -> None:
        try:
            self.loop.run_realtime(self._stop_loop, self._on_tick)
        except BaseException as exc:  # report, command zero, let the owner decide
            self.loop_error = exc
            log.exception("controller service: the control loop stopped")
            self.emit(f"fault: control loop stopped: {type(exc).__name__}: {exc}", "fault")
            try:
                self.loop.robot.write(Command.zero())
            finally:
                self.failed.set()

    def _on_tick(self, feedback: Feedback, result: StepResult) -> None:
        loop = self.loop
        if self.recording is not None:
            self.recording.tick(feedback, result.command)
        self.mode = result.mode
        self.resets.observe(result)
        for text in result.events:
            self.outbox.add_event(Event(text, feedback.stamp))
        op = loop.state.operator
        if op.seq != self._op_seq:  # this tick took a new input: tick() takes it, then reads
            self._op_seq = op.seq
            sent = self.gate.sent_stamp(op.seq)
            if sent is not None:
                self._op_sent, self._op_applied = sent, feedback.stamp
        tick = loop.stats.ticks
        if tick % self.state_decimation == 0:
            cfg = feedback.kinematics  # the world process computed them, or:
            if cfg is None:
                cfg = loop.tracker.robot.configuration(feedback.q())  # loop thread: shared pin data
            self.outbox.offer_state(
                _StampedSnapshot(
                    feedback=feedback,
                    result=result,
                    T_odom_contact=cfg.T_odom_contact.copy(),
                    force_setpoint=loop.tracker.params.force_setpoint,
                    operator_base=loop.state.operator.base_velocity,
                    tick=tick,
                    operator_sent_stamp=self._op_sent,
                    operator_applied_stamp=self._op_applied,
                )
            )

    # --- helpers ------------------------------------------------------------------------------

    def _recorded_put(self, what: str, data: bytes, stamp: float) -> None:
        if self.recording is not None:
            topic, type_name = _PUBLISHED[what]
            self.recording.published(topic, type_name, data, stamp)

    def _retract(self, timeout: float) -> None:
        if self.mode is not Mode.RETRACT:
            self.loop.submit_request(Request.RETRACT)
        self.emit(f"shutting down: retracting from mode {self.mode}", "info")
        deadline = time.monotonic() + timeout
        time.sleep(0.02)  # let the request reach a tick
        while self.mode in NEAR_SURFACE | {Mode.RETRACT} and self._loop_thread.is_alive():
            if time.monotonic() > deadline:
                self.emit(f"shutting down: retract unfinished after {timeout:.1f} s", "warn")
                return
            time.sleep(0.01)

    def _publisher(self, key: str, type_name: str, stream: qos.StreamQos) -> Any:
        pub = self.session.declare_publisher(
            key, encoding=codec.encoding_of(type_name), **stream.publisher_options()
        )
        self._publishers.append(pub)
        return pub


_PUBLISHED = {
    "state": (topics.STATE, t.CONTROLLER_STATE),
    "events": (topics.EVENTS, t.CONTROLLER_EVENT),
}


def _guarded(callback: Any) -> Any:
    """A Zenoh callback that logs instead of raising into Zenoh's thread."""

    def run(arg: Any) -> None:
        try:
            callback(arg)
        except Exception:
            log.exception("controller service: %s failed", callback.__name__)

    return run


def _undeclare(entity: Any) -> None:
    try:
        entity.undeclare()
    except Exception as exc:  # already gone with its session
        log.debug("controller service: undeclare failed: %s", exc)

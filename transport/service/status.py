"""The controller service's 10 Hz status thread: ``ControllerStatus``, lease expiry and the
reports of refused operator commands.

``ControllerStatus`` carries one count of refused operator commands (``operator_refused``: the
gate's classes plus the tracker's own backstop). The per-class counts (``decode``, ``lease``,
``sequence``, ``shutdown``, ``tracker``) and the latest reason of each go out as warn events,
at most one per class and second, and are readable in-process (``StatusReporter.refusals``).

The lease shows as the holder's display name and the lease's public id, never its token: a
console holds the lease while the status carries the id its acquire returned.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from controller.loop import ControlLoop
from transport.service.lease import Lease
from transport.service.operator_gate import OperatorGate
from transport.service.recording import ServiceRecording
from transport.service.robot_health import RobotHealth
from transport.wire import codec, controller_messages, topics
from transport.wire import msgtypes as t

log = logging.getLogger(__name__)

REFUSAL_REPORT_PERIOD = 1.0  # at most one warn event per refusal class in this time [s]
CLOCK_TOLERANCE = 1.0  # feedback stamps this far off the controller clock are reported [s]


class ReportedService(Protocol):
    """What the status reads of the service it reports on
    (``transport.service.controller_service.ControllerService``)."""

    loop: ControlLoop
    robot: str
    controller_id: str
    gate: OperatorGate
    lease: Lease
    recording: ServiceRecording | None
    clock: Callable[[], float]

    def health(self) -> RobotHealth: ...

    def emit(self, text: str, level: str | None = None) -> None: ...


class StatusReporter(threading.Thread):
    """Publishes ``ControllerStatus`` every ``period`` [s] against absolute deadlines.

    Args:
        service: the service reported on.
        target: ``sim`` or ``ros``.
        period: status period [s] (0.1: 10 Hz).
    """

    def __init__(self, service: ReportedService, target: str, period: float = 0.1) -> None:
        super().__init__(name="omnisurf-status", daemon=True)
        self.service = service
        self.target = target
        self.period = float(period)
        self.publisher: Any = None
        self.published = 0
        self.loop_rate_hz = 0.0
        self._halt = threading.Event()
        self._reported: dict[str, int] = {}
        self._last_report = 0.0
        self._clock_checked = False

    def refusals(self) -> dict[str, int]:
        """Refused operator commands so far per class, including the tracker's backstop."""
        counts, _ = self.service.gate.snapshot()
        tracker = int(self.service.loop.state.operator_refused)
        if tracker:
            counts["tracker"] = tracker
        return counts

    def stop(self) -> None:
        """Ends the thread (after its current period)."""
        self._halt.set()
        if self.is_alive():
            self.join(timeout=1.0)

    def run(self) -> None:
        svc = self.service
        next_time = time.monotonic()
        prev_ticks, prev_time = svc.loop.stats.ticks, next_time
        while not self._halt.wait(max(0.0, next_time - time.monotonic())):
            now = time.monotonic()
            next_time += self.period
            if next_time < now:  # fell behind (a stalled process): no burst to catch up
                next_time = now + self.period
            ticks = svc.loop.stats.ticks
            if now > prev_time:
                self.loop_rate_hz = (ticks - prev_ticks) / (now - prev_time)
            prev_ticks, prev_time = ticks, now
            try:
                svc.lease.expire()
                self._check_clock()
                self._report_refusals(now)
                self._publish(ticks)
            except Exception:  # never let the status thread die of one bad period
                log.exception("controller service: status period failed")

    def _publish(self, ticks: int) -> None:
        svc, stats = self.service, self.service.loop.stats
        pct = stats.percentiles_us()
        health = svc.health()
        rec = svc.recording
        stamp = svc.clock()  # before the lease is read: a status tells the lease as of its stamp
        holder, lease_id = svc.lease.public()
        msg = controller_messages.status_msg(
            stamp=stamp,
            controller_id=svc.controller_id,
            robot=svc.robot,
            target=self.target,
            lease_holder=holder,
            lease_id=lease_id,
            ticks=ticks,
            overruns=stats.overruns,
            operator_refused=sum(self.refusals().values()),
            tick_p50_us=pct["tick_p50_us"],
            tick_p99_us=pct["tick_p99_us"],
            loop_rate_hz=self.loop_rate_hz,
            robot_fault=health.fault_kind,
            robot_fault_reason=health.fault_reason,
            safety_mode=health.safety_mode,
            robot_mode=health.robot_mode,
            speed_scaling=health.speed_scaling,
            recording_path=str(rec.path) if rec is not None else "",
            recording_dropped=rec.dropped if rec is not None else 0,
            # Bounded: the status is small (the path and the OS's reason fit).
            recording_error=rec.recorder.error[:400] if rec is not None else "",
        )
        data = codec.encode(msg)
        if self.publisher is not None:
            self.publisher.put(data)
            self.published += 1
        if rec is not None:
            rec.published(topics.STATUS, t.CONTROLLER_STATUS, data, svc.clock())

    def _report_refusals(self, now: float) -> None:
        if now - self._last_report < REFUSAL_REPORT_PERIOD:
            return
        counts, reasons = self.service.gate.snapshot()
        for kind, n in sorted(counts.items()):
            new = n - self._reported.get(kind, 0)
            if new > 0:
                self.service.emit(
                    f"operator commands refused ({kind}): {new} since the last report, {n} in "
                    f"all; latest: {reasons.get(kind, '')}",
                    "warn",
                )
                self._last_report = now
        self._reported = counts

    def _check_clock(self) -> None:
        feedback = self.service.loop.last_feedback
        if self._clock_checked or feedback is None:
            return
        self._clock_checked = True
        off = feedback.stamp - self.service.clock()
        if abs(off) > CLOCK_TOLERANCE:
            self.service.emit(
                f"fault: feedback stamps are {off:+.1f} s off the controller clock; operator "
                "input freshness (the deadman) cannot be judged: stamp feedback with the loop's "
                "clock (sim.service_target.WallClockRobot)",
                "fault",
            )

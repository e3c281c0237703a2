"""The safety relay: the only publisher of the arm's and the base's command topics.

The UR driver's ``forward_velocity_controller`` re-applies its last command forever, so a
controller that dies, hangs or is cut off leaves the arm moving. The relay runs on the robot's
computer beside zenoh-bridge-ros2dds; the controller publishes to it (``keys.relay_arm``,
``keys.relay_base``) and it forwards each valid command at once, clamped to the profile's
limits, to the bridge keys of the profile's command topics.

It stops the robot (zeros on the arm AND the base at once, then at 500 Hz on the arm and 100 Hz
on the base for one second, then silence: the robot's own controllers hold zero) when:

- no valid arm command, or no valid base command, arrived for ``timeout`` [s];
- the controller's liveliness token (``keys.alive(robot)``) goes away;
- a command is malformed, of another type or holds a non-finite number.

Each stop is reported on ``keys.relay_events(robot)`` and stderr. Forwarding resumes only when
a valid arm command and a valid base command arrived after the stop, both within ``timeout``,
and the controller's token is present.

The watchdog is a thread of its own that sleeps to absolute deadlines (``time.monotonic``): the
exact instant the older of the two streams times out while forwarding, the next period while
sending zeros. It never waits on Zenoh (its puts are ``DROP``; events go through the reporter's
thread). The command and token callbacks (Zenoh's threads) act at once: a refused command or a
lost token sends the first zeros from the callback itself. One lock orders every put on the
robot's keys, so no forwarded command can follow the zeros of a stop.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TextIO

import zenoh

from transport.relay.commands import (
    Accepted,
    Refused,
    arm_payload,
    base_payload,
    read_arm,
    read_base,
)
from transport.relay.config import (
    BASE_EVERY,
    CLOSE_ZEROS,
    HELD_POLL,
    PERIOD,
    REPORT_EVERY,
    RT_PRIORITY,
    STREAMS,
    ZERO_FOR,
    RelayConfig,
    RelayStats,
    State,
)
from transport.relay.reporter import Reporter
from transport.wire import keys, qos
from transport.wire import msgtypes as t

_log = logging.getLogger(__name__)


class Relay:
    """The safety relay on one Zenoh session (see the module).

    Args:
        session: an open Zenoh session that reaches the bridge and the controller; the caller
            closes it after ``close()``.
        config: the settings.
        stream: where reports are written as lines (None: only on the events key).
        clock: the monotonic clock [s].
    """

    def __init__(
        self,
        session: Any,
        config: RelayConfig,
        stream: TextIO | None = sys.stderr,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self.timeout = config.watch_timeout
        self.robot = config.robot_name
        profile = config.profile
        self.arm_key = profile.key(profile.arm.command_topic)
        self.base_key = profile.key(profile.base.command_topic)
        self.base_type = profile.base.command_type
        self.stats = RelayStats()
        self._session = session
        self._stream = stream
        self._clock = clock
        self._limits = profile.arm.joint_speed_limits
        self._lin, self._ang = profile.base.linear_limit, profile.base.angular_limit
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._state = State.HELD
        self._token = False
        self._last = dict.fromkeys(STREAMS, -float("inf"))  # arrival of the newest valid one
        self._latest: dict[str, bytes] = {}
        self._stop_at = -float("inf")
        self._zero_until = 0.0
        self._next_zero = 0.0
        self._zero_n = 0
        self._warned: dict[str, float] = {}
        self._arm_zero = arm_payload([0.0] * 6)
        self._base_zero = base_payload([0.0] * 3, self.base_type)
        self._declared: list[Any] = []
        self._pubs: dict[str, Any] = {}
        self._reporter: Reporter | None = None
        self._thread: threading.Thread | None = None

    # --- life ---------------------------------------------------------------------------------

    def start(self) -> None:
        """Declares the publishers, the token and the subscribers and starts the watchdog,
        which sends zeros for one second first (a relay restarted after a crash)."""
        s, r = self._session, self.robot
        opts = qos.ROBOT_COMMAND.publisher_options()
        # No encoding: the bridge neither sets nor reads one.
        self._pubs = {
            "arm": s.declare_publisher(self.arm_key, **opts),
            "base": s.declare_publisher(self.base_key, **opts),
        }
        self._reporter = Reporter(s, r, self._stream, self._clock)
        self._declared.append(s.liveliness().declare_token(keys.relay_alive(r)))
        with self._lock:
            self._begin_stop_locked(self._clock(), "relay started", level="info")
        self._thread = threading.Thread(target=self._watch, name="relay-watchdog", daemon=True)
        self._thread.start()
        self._declared.append(
            s.liveliness().declare_subscriber(
                keys.alive(r), self._guard(self._on_token), history=True
            )
        )
        self._declared.append(s.declare_subscriber(keys.relay_arm(r), self._guard(self._on_arm)))
        self._declared.append(s.declare_subscriber(keys.relay_base(r), self._guard(self._on_base)))

    def close(self, reason: str = "relay closing") -> None:
        """Zeros on the arm and the base (a few times, one period apart), then undeclares
        everything; idempotent. The session stays open."""
        with self._lock:
            if self._state is State.CLOSED:
                return
            self._state = State.CLOSED
            self._put_zeros(base=True)
        self._wake.set()
        self._report("info", f"stopped arm and base: {reason}; relay closing")
        for _ in range(CLOSE_ZEROS - 1):
            time.sleep(PERIOD)
            with self._lock:
                self._put_zeros(base=True)
        if self._thread is not None:
            self._thread.join(1.0)
        for d in reversed(self._declared):
            with contextlib.suppress(Exception):
                d.undeclare()
        self._declared.clear()
        if self._reporter is not None:
            self._reporter.close()
        for pub in self._pubs.values():
            with contextlib.suppress(Exception):
                pub.undeclare()

    @property
    def state(self) -> State:
        """The relay's state now."""
        return self._state

    def alive(self) -> bool:
        """The watchdog thread runs."""
        return self._thread is not None and self._thread.is_alive()

    # --- callbacks (Zenoh threads) ------------------------------------------------------------

    def _guard(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        def call(sample: Any) -> None:
            try:
                fn(sample)
            except Exception:  # never let anything escape into a Zenoh thread
                self.stats.errors += 1
                _log.exception("relay callback failed")

        return call

    def _on_arm(self, sample: Any) -> None:
        now = self._clock()
        res = _read(lambda: read_arm(sample.payload, sample.encoding, self._limits))
        payload = arm_payload(res.values) if isinstance(res, Accepted) else b""
        self._accept("arm", res, payload, now)

    def _on_base(self, sample: Any) -> None:
        now = self._clock()
        res = _read(
            lambda: read_base(sample.payload, sample.encoding, self.base_type, self._lin, self._ang)
        )
        payload = base_payload(res.values, self.base_type) if isinstance(res, Accepted) else b""
        self._accept("base", res, payload, now)

    def _accept(self, stream: str, res: Accepted | Refused, payload: bytes, now: float) -> None:
        with self._lock:
            if self._state is State.CLOSED:
                return
            if isinstance(res, Refused):
                self.stats.refused[stream] += 1
                self._stop_locked(now, f"{stream} command refused: {res.reason}")
                return
            if res.clamped:
                self.stats.clamped[stream] += 1
                self._warn_locked(now, f"clamp-{stream}", res.clamped)
            self._last[stream] = now
            self._latest[stream] = payload
            if self._state is State.FORWARDING:
                self._forward(stream, payload)
            elif self._can_resume_locked(now):
                self._state = State.FORWARDING
                for s in STREAMS:
                    self._forward(s, self._latest[s])
                self._report("info", "forwarding: fresh arm and base commands, controller present")

    def _on_token(self, sample: Any) -> None:
        now = self._clock()
        present = sample.kind == zenoh.SampleKind.PUT
        with self._lock:
            if self._state is State.CLOSED or present == self._token:
                return
            self._token = present
            if not present:
                self._stop_locked(now, f"the controller's token {keys.alive(self.robot)} is gone")
                return
        self._report("info", f"the controller's token {keys.alive(self.robot)} is present")

    # --- watchdog (its own thread) ------------------------------------------------------------

    def _watch(self) -> None:
        self.stats.realtime = self.config.realtime and realtime_priority()
        while True:
            self._wake.clear()  # before reading the state: a stop set after this wakes the wait
            with self._lock:
                now = self._clock()
                state = self._state
                if state is State.CLOSED:
                    return
                wake_at = now + HELD_POLL
                if state is State.FORWARDING:
                    oldest = min(self._last.values())
                    if now - oldest >= self.timeout:
                        silent = [s for s in STREAMS if now - self._last[s] >= self.timeout]
                        ms = (now - oldest) * 1e3
                        self._stop_locked(
                            now,
                            f"no valid {' and '.join(silent)} command for {ms:.1f} ms "
                            f"(timeout {self.timeout * 1e3:.0f} ms)",
                        )
                    else:
                        wake_at = oldest + self.timeout
                if self._state is State.ZEROING:
                    if now >= self._zero_until:
                        self._state = State.HELD
                        self._report(
                            "info",
                            f"zeros sent for {ZERO_FOR:.0f} s ({self._zero_n} periods); holding "
                            "until fresh arm and base commands and the controller's token",
                        )
                    else:
                        if now >= self._next_zero:
                            self._zero_n += 1
                            self._put_zeros(base=self._zero_n % BASE_EVERY == 0)
                            self._next_zero += PERIOD
                            if self._next_zero <= now:  # late: skip the missed periods, no burst
                                self._next_zero = now + PERIOD
                        wake_at = min(self._next_zero, self._zero_until)
            if not self._wake.wait(max(0.0, wake_at - self._clock())):
                late = self._clock() - wake_at  # how late the deadline's wake-up was
                st = self.stats
                st.late_max = max(st.late_max, late)
                st.late_over_period += late > PERIOD

    # --- under the lock -----------------------------------------------------------------------

    def _stop_locked(self, now: float, reason: str) -> None:
        if self._state is State.FORWARDING:
            self.stats.stops.append(reason)
            self._begin_stop_locked(now, reason, level="fault")
            return
        # Already stopped: only commands after this count as fresh.
        self._stop_at = now
        self._warn_locked(now, f"stopped-{reason.split(':')[0]}", f"{reason} (already stopped)")

    def _begin_stop_locked(self, now: float, reason: str, level: str) -> None:
        self._state = State.ZEROING
        self._stop_at = now
        self._zero_until = now + ZERO_FOR
        self._next_zero = now + PERIOD
        self._zero_n = 0
        self._put_zeros(base=True)
        self._wake.set()
        self._report(level, f"stopped arm and base: {reason}")

    def _can_resume_locked(self, now: float) -> bool:
        if not self._token:
            self._warn_locked(now, "no-token", "commands held: the controller's token is absent")
            return False
        return all(
            self._stop_at < self._last[s] and now - self._last[s] < self.timeout for s in STREAMS
        )

    def _warn_locked(self, now: float, what: str, text: str) -> None:
        if now - self._warned.get(what, -float("inf")) >= REPORT_EVERY:
            self._warned[what] = now
            self._report("warn", text)

    def _forward(self, stream: str, payload: bytes) -> None:
        if self._put(stream, payload):
            self.stats.forwarded[stream] += 1

    def _put_zeros(self, base: bool) -> None:
        if self._put("arm", self._arm_zero):
            self.stats.zeros["arm"] += 1
        if base:
            payload = self._base_zero
            if self.base_type == t.TWIST_STAMPED:  # stamped now
                payload = base_payload([0.0] * 3, self.base_type)
            if self._put("base", payload):
                self.stats.zeros["base"] += 1

    def _put(self, stream: str, payload: bytes) -> bool:
        try:
            self._pubs[stream].put(payload)
        except Exception:  # a closing session; DROP never waits
            self.stats.errors += 1
            _log.debug("relay put on %s failed", stream, exc_info=True)
            return False
        return True

    def _report(self, level: str, text: str) -> None:
        if self._reporter is not None:
            self._reporter.report(level, text)


def _read(fn: Callable[[], Accepted | Refused]) -> Accepted | Refused:
    try:
        return fn()
    except Exception as exc:  # the readers never raise; this is the last guard
        return Refused(f"cannot read the command ({type(exc).__name__}: {exc})")


def realtime_priority(priority: int = RT_PRIORITY) -> bool:
    """SCHED_FIFO at ``priority`` for the calling thread and the threads it starts from now
    on, when the system allows it (root or CAP_SYS_NICE); False when it does not.

    ``omnisurf relay`` calls it before opening its session, so Zenoh's threads and every thread
    that takes the GIL share the watchdog's priority: a woken watchdog then never waits for a
    GIL held by a thread that the rest of the machine's load keeps off the CPU.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError):
        return False
    return True


__all__ = ["Relay", "realtime_priority"]

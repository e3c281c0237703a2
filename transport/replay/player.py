"""Replaying a session recording (MCAP, see ``transport.recording.writer``) on Zenoh at its
recorded timing.

Each recorded message is published as recorded (its CDR bytes, encoding
``codec.encoding_of(type)``) at ``(log_time - start) / speed`` after the replay began, under the
replay's own root (``keys.REPLAY_ROOT``), so a console joined to the replay (``omnisurf console
--replay``) sees the session as if live, and nothing on a live robot's keys takes it for one:

    /omnisurf/state    -> omnisurf_replay/<robot>/state   (qos.STATE)
    /omnisurf/events   -> omnisurf_replay/<robot>/events  (qos.EVENTS)

With ``robot_feedback`` also the robot's feedback, under ``ros/`` of the same root (never on the
bridge's keys, where a controller would take it for its robot's):

    /joint_states                           -> omnisurf_replay/<robot>/ros/joint_states
    /force_torque_sensor_broadcaster/wrench -> omnisurf_replay/<robot>/ros/force_torque_...

Commands are never published: ``/omnisurf/cmd/*`` (the operator's) and the robot commands
(``/robot/robotnik_base_control/cmd_vel``, the arm's) are skipped, and every key is checked to
lie under the replay's root and off every command key before it is declared
(``transport.replay.routes``).
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from transport.recording.reader import iter_messages, recording_info
from transport.replay.clock import ReplayClock, ReplayClockError, check_speed
from transport.replay.routes import ReplayError, Route, routes
from transport.replay.stats import ReplayStats
from transport.wire import codec, keys, topics

_SPIN_S = 0.0005  # the last stretch before a message's time is spun, not slept
_READ_MARGIN_S = 0.0015  # no read-ahead this close to a message's time (more than a chunk's read)
_READ_AHEAD = 4096  # messages held ahead at most
_WAIT_S = 0.2  # longest wait before the loop looks at the clock and the stop flag again


@dataclass(frozen=True, slots=True)
class ReplayPosition:
    """A snapshot of where a replay is.

    Attributes:
        file_name: the recording's file name.
        position: from the recording's first message [s], within [0, duration].
        duration: first to last message [s].
        speed: time scale.
        paused: nothing is published.
        ended: the last message was published.
    """

    file_name: str
    position: float
    duration: float
    speed: float
    paused: bool
    ended: bool


class Replayer:
    """Publishes a recording on Zenoh at its recorded timing (see the module), under control:
    ``play``, ``pause``, ``set_speed`` and ``seek`` may be called from any thread while ``run``
    publishes.

    Args:
        path: the MCAP recording.
        session: an open Zenoh session (``transport.wire.session.open_session``).
        robot: the robot name of the replay's keys ``omnisurf_replay/<robot>/...``.
        speed: time scale (2.0: twice as fast), in [0.05, 20].
        start_s: start this many seconds into the recording [s].
        robot_feedback: also publish ``/joint_states`` and the wrench (under ``ros/``).
        paused: start paused (the first state is published, then nothing until ``play``).
        hold: at the end, stay (paused at the end) until a seek or ``stop`` instead of returning.

    Raises:
        ReplayError: bad speed or start, an unreadable recording, or a route onto a command key.
    """

    def __init__(
        self,
        path: str | Path,
        session: Any,
        *,
        robot: str = "sim",
        speed: float = 1.0,
        start_s: float = 0.0,
        robot_feedback: bool = False,
        paused: bool = False,
        hold: bool = False,
    ) -> None:
        if not start_s >= 0:
            raise ReplayError(f"start {start_s} s: allowed >= 0")
        try:
            check_speed(speed)
        except ReplayClockError as exc:
            raise ReplayError(str(exc)) from None
        self.path = Path(path)
        self.session = session
        self.robot = robot
        self.hold = hold
        self.table = routes(robot, robot_feedback)
        try:
            self.info = recording_info(self.path)
        except Exception as exc:
            raise ReplayError(f"{self.path}: not a readable recording ({exc})") from None
        self.origin_ns = int(self.info["start_ns"])
        self.clock = ReplayClock.start(
            self.info["duration_s"], time.perf_counter(), start_s, speed, paused
        )
        self.ended = False
        self.stats = ReplayStats()
        self.on_change: Callable[[], None] | None = None  # after every change (any thread)
        self._cond = threading.Condition()
        self._stopped = False
        # Set by request_stop (a signal handler): a plain attribute, read by run without a lock.
        self._stop_requested = False
        self._preview = paused  # publish one state while paused, so a console shows where

    # --- control (any thread) ------------------------------------------------------------------

    def position(self) -> ReplayPosition:
        """Where the replay is now."""
        with self._cond:
            c = self.clock
            return ReplayPosition(
                self.path.name,
                c.clip(c.position(time.perf_counter())),
                c.duration,
                c.speed,
                c.paused,
                self.ended,
            )

    def play(self) -> None:
        """Plays on (from the start when it had ended)."""
        with self._cond:
            now = time.perf_counter()
            if self.ended:
                self.clock.seek(0.0, now)
            self.clock.play(now)
        self._changed()

    def pause(self) -> None:
        """Stops publishing; the position stays."""
        with self._cond:
            self.clock.pause(time.perf_counter())
        self._changed()

    def set_speed(self, speed: float) -> None:
        """Changes the time scale from now on.

        Raises:
            ReplayClockError: speed outside [0.05, 20].
        """
        with self._cond:
            self.clock.set_speed(speed, time.perf_counter())
        self._changed()

    def seek(self, position: float) -> float:
        """Jumps to ``position`` [s] from the recording's start (clipped to the recording);
        returns it. While paused, the first state from there is published at once.

        Raises:
            ReplayClockError: not a finite position.
        """
        with self._cond:
            to = self.clock.seek(position, time.perf_counter())
            self._preview = self.clock.paused
        self._changed()
        return to

    def request_stop(self) -> None:
        """Ends ``run`` within its wait period (0.2 s), taking no lock: the one way to stop from
        a signal handler, which may run while this thread holds the replay's locks."""
        self._stop_requested = True

    def stop(self) -> None:
        """Ends ``run`` at once (any thread but a signal handler: see ``request_stop``)."""
        with self._cond:
            self._stopped = True
        self._changed()

    def _changed(self) -> None:
        with self._cond:
            self._cond.notify_all()
        if self.on_change is not None:
            self.on_change()

    # --- publishing ----------------------------------------------------------------------------

    def run(
        self,
        wait_subscriber_s: float = 0.0,
        stop: Callable[[], bool] | None = None,
        on_published: Callable[[str, int], None] | None = None,
    ) -> ReplayStats:
        """Publishes until the end (with ``hold``: until ``stop``); returns what it did.

        Args:
            wait_subscriber_s: first wait up to this long until the state key has a subscriber.
            stop: polled between messages; True ends the replay.
            on_published: called with (topic, log_time_ns) after each publication.
        """
        stats = self.stats
        publishers: dict[str, Any] = {}
        declared: list[Any] = []
        for ch in self.info["channels"]:
            if ch["topic"] not in self.table and ch["count"]:
                stats.skipped[ch["topic"]] = ch["count"]
        try:
            state_pub = _publisher(
                self.session, self.table[topics.STATE], codec.encoding_of(_STATE_TYPE)
            )
            publishers[topics.STATE] = state_pub
            declared.append(state_pub)
            _wait_matching(state_pub, wait_subscriber_s, lambda: self._should_stop(stop))
            with self._cond:
                self.clock.restart_at(time.perf_counter())
            wall0: float | None = None
            seeks = -1
            ahead: _ReadAhead | None = None
            pending: tuple[str, str, int, bytes] | None = None
            now = time.perf_counter
            while True:
                if self._stop_requested:
                    break
                with self._cond:
                    if self._should_stop(stop):
                        break
                    if self.clock.seeks != seeks:  # (re)start reading at the position
                        seeks = self.clock.seeks
                        at = self.clock.anchor  # the seek's target (or the start)
                        start_ns = self.origin_ns + int(round(at * 1e9))
                        ahead = _ReadAhead(iter_messages(self.path, list(self.table), start_ns))
                        pending, self.ended = None, False
                    preview = self._preview
                assert ahead is not None
                if pending is None:
                    pending = ahead.next()
                if pending is None:  # the end
                    if not self._reached_end():
                        break
                    continue
                topic, type_name, log_time, data = pending
                with self._cond:
                    if self.clock.seeks != seeks:
                        continue
                    due = self.clock.due((log_time - self.origin_ns) / 1e9)
                if preview:
                    due = now()  # paused after a seek: show where, at once
                    if topic == topics.STATE:
                        with self._cond:
                            self._preview = False
                if due - now() > _SPIN_S:
                    ahead.fill(min(due, now() + _WAIT_S) - _READ_MARGIN_S)  # use the slack
                    left = due - now()
                    if left > _SPIN_S:
                        with self._cond:  # woken early by any control change
                            self._cond.wait(min(left - _SPIN_S, _WAIT_S))
                        continue  # the clock may have changed: due again
                _sleep_until(due)
                pub = publishers.get(topic)
                if pub is None:
                    encoding = codec.encoding_of(type_name)
                    pub = publishers[topic] = _publisher(self.session, self.table[topic], encoding)
                    declared.append(pub)
                pub.put(data)
                pending = None
                t_pub = now()
                if wall0 is None:
                    wall0 = t_pub
                if not preview:
                    stats.late_s.append(max(0.0, t_pub - due))
                stats.published[topic] = stats.published.get(topic, 0) + 1
                stats.duration_s = t_pub - wall0
                if on_published is not None:
                    on_published(topic, log_time)
        finally:
            for pub in reversed(declared):
                with contextlib.suppress(Exception):  # the session closed already
                    pub.undeclare()
        return stats

    def _should_stop(self, stop: Callable[[], bool] | None) -> bool:
        return self._stopped or self._stop_requested or (stop is not None and stop())

    def _reached_end(self) -> bool:
        """Marks the end; with ``hold`` pauses there and waits a while (True: keep running)."""
        first = False
        with self._cond:
            if not self.ended:
                self.ended, first = True, True
                if self.hold:  # at the end (the position clips there); play restarts
                    self.clock.pause(time.perf_counter())
        if first:
            self._changed()
        if not self.hold:
            return False
        with self._cond:
            if not (self._stopped or self._stop_requested) and self.ended:
                self._cond.wait(_WAIT_S)
        return True


def replay(
    path: str | Path,
    session: Any,
    *,
    robot: str = "sim",
    speed: float = 1.0,
    start_s: float = 0.0,
    robot_feedback: bool = False,
    wait_subscriber_s: float = 0.0,
    stop: Callable[[], bool] | None = None,
    on_published: Callable[[str, int], None] | None = None,
) -> ReplayStats:
    """Publishes a recording on ``session`` at its recorded timing, start to end, without
    control (see ``Replayer`` for the arguments).

    Raises:
        ReplayError: bad speed or start, or a route onto a command key.
    """
    replayer = Replayer(
        path, session, robot=robot, speed=speed, start_s=start_s, robot_feedback=robot_feedback
    )
    return replayer.run(wait_subscriber_s, stop=stop, on_published=on_published)


_STATE_TYPE = keys.TYPES["state"]


def _publisher(session: Any, route: Route, encoding: str) -> Any:
    return session.declare_publisher(
        route.key, encoding=encoding, **route.stream.publisher_options()
    )


def _wait_matching(pub: Any, timeout_s: float, stopped: Callable[[], bool]) -> bool:
    """Waits until ``pub`` has a subscriber, ``timeout_s`` [s] pass or ``stopped()``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pub.matching_status.matching:
            return True
        if stopped():
            return False
        time.sleep(0.01)
    return timeout_s <= 0 or bool(pub.matching_status.matching)


class _ReadAhead:
    """Messages read ahead of their time, so that reading a chunk (decompressing and parsing it
    costs far more than publishing one message) happens in the slack before a message is due
    instead of delaying it."""

    def __init__(self, source: Iterator[tuple[str, str, int, bytes]]) -> None:
        self.source = source
        self.pending: collections.deque[tuple[str, str, int, bytes]] = collections.deque()
        self.done = False

    def next(self) -> tuple[str, str, int, bytes] | None:
        if not self.pending:
            self._pull()
        return self.pending.popleft() if self.pending else None

    def fill(self, until: float) -> None:
        while not self.done and len(self.pending) < _READ_AHEAD and time.perf_counter() < until:
            self._pull()

    def _pull(self) -> None:
        if self.done:
            return
        try:
            self.pending.append(next(self.source))
        except StopIteration:
            self.done = True


def _sleep_until(due: float) -> None:
    while True:
        left = due - time.perf_counter()
        if left <= 0:
            return
        if left > _SPIN_S:
            time.sleep(left - _SPIN_S)
        else:
            time.sleep(0)  # spin, but let Zenoh's threads take the GIL

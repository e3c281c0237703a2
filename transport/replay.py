"""Replaying a session recording (MCAP, see ``transport.recorder``) on Zenoh at its recorded timing.

Each recorded message is published as recorded (its CDR bytes, encoding
``codec.encoding_of(type)``) on the live key of its stream, at ``(log_time - start) / speed``
after the replay began, so a console connected to the replayer sees the session as if live:

    /omnisurf/state    -> omnisurf/<robot>/state   (qos.STATE)
    /omnisurf/events   -> omnisurf/<robot>/events  (qos.EVENTS)

With ``robot_feedback`` also the robot's feedback, on the keys of zenoh-bridge-ros2dds (off by
default: a controller on the same network would take it for its robot's):

    /joint_states                           -> joint_states                           (qos.BRIDGE)
    /force_torque_sensor_broadcaster/wrench -> force_torque_sensor_broadcaster/wrench (qos.BRIDGE)

Commands are never published: ``/omnisurf/cmd/*`` (the operator's) and the robot commands
(``/robot/robotnik_base_control/cmd_vel``, the arm's) are skipped, and every key is checked
against ``keys.commands(robot)`` and the bridge's command keys before it is declared.
"""

from __future__ import annotations

import collections
import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from transport import codec, keys, qos
from transport.errors import TransportError
from transport.recorder import TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_STATE, TOPIC_WRENCH
from transport.recording_reader import iter_messages, recording_info

_SPIN_S = 0.0005  # the last stretch before a message's time is spun, not slept
_READ_MARGIN_S = 0.0015  # no read-ahead this close to a message's time (a chunk takes ~1 ms)
_READ_AHEAD = 4096  # messages held ahead at most


class ReplayError(TransportError):
    """A recording cannot be replayed (unreadable, nothing to publish, a command key)."""


@dataclass(frozen=True, slots=True)
class Route:
    """Where one recorded topic goes: its live key and QoS."""

    key: str
    stream: qos.StreamQos


@dataclass
class ReplayStats:
    """What a replay did.

    Attributes:
        published: messages published, per recorded topic.
        skipped: messages never published (no route: commands, other topics), per topic (whole
            recording).
        duration_s: wall time from the first scheduled message to the last publication [s].
        late_s: per published message, how late it was published [s] (>= 0, schedule error).
    """

    published: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    duration_s: float = 0.0
    late_s: list[float] = field(default_factory=list)


def routes(robot: str, robot_feedback: bool = False) -> dict[str, Route]:
    """Recorded topic -> live key and QoS (see the module); raises ``ReplayError`` when a key
    would be a command key."""
    out = {
        TOPIC_STATE: Route(keys.state(robot), qos.STATE),
        TOPIC_EVENTS: Route(keys.events(robot), qos.EVENTS),
    }
    if robot_feedback:
        ros = keys.RosTopics()
        out[TOPIC_JOINT_STATES] = Route(ros.key("joint_states"), qos.BRIDGE["joint_states"])
        out[TOPIC_WRENCH] = Route(ros.key("wrench"), qos.BRIDGE["wrench"])
    for route in out.values():
        check_not_command(route.key, robot)
    return out


def command_keys(robot: str) -> list[str]:
    """Every key expression a replay must never publish on."""
    ros = keys.RosTopics()
    return [keys.commands(robot), ros.key("arm_command"), ros.key("base_command")]


def check_not_command(key: str, robot: str) -> None:
    """Raises ``ReplayError`` when ``key`` intersects a command key of ``robot``."""
    import zenoh

    for forbidden in command_keys(robot):
        if zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(forbidden)):
            raise ReplayError(f"replay refuses to publish on {key!r}: a command key ({forbidden})")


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
    """Publishes a recording on ``session`` at its recorded timing (see the module).

    Args:
        path: the MCAP recording.
        session: an open Zenoh session (``transport.session.open_session``).
        robot: the robot name of the live keys ``omnisurf/<robot>/...``.
        speed: time scale (2.0: twice as fast).
        start_s: skip the first ``start_s`` seconds of the recording [s].
        robot_feedback: also publish ``/joint_states`` and the wrench on the bridge keys.
        wait_subscriber_s: first wait up to this long until the state key has a subscriber.
        stop: polled between messages; True ends the replay.
        on_published: called with (topic, log_time_ns) after each publication.

    Raises:
        ReplayError: bad speed or start, or a route onto a command key.
    """
    if not speed > 0:
        raise ReplayError(f"speed {speed}: allowed > 0")
    if not start_s >= 0:
        raise ReplayError(f"start {start_s} s: allowed >= 0")
    path = Path(path)
    table = routes(robot, robot_feedback)
    publishers: dict[str, Any] = {}
    declared: list[Any] = []
    stats = ReplayStats()
    try:
        info = recording_info(path)
        origin_ns = int(info["start_ns"]) + int(round(start_s * 1e9))
        for ch in info["channels"]:
            if ch["topic"] not in table and ch["count"]:
                stats.skipped[ch["topic"]] = ch["count"]
        state_pub = _publisher(session, table[TOPIC_STATE], codec.encoding_of(_STATE_TYPE))
        publishers[TOPIC_STATE] = state_pub
        declared.append(state_pub)
        _wait_matching(state_pub, wait_subscriber_s)
        wall0: float | None = None
        now = time.perf_counter
        ahead = _ReadAhead(iter_messages(path, list(table), origin_ns))
        while (item := ahead.next()) is not None:
            topic, type_name, log_time, data = item
            if stop is not None and stop():
                break
            route = table[topic]
            pub = publishers.get(topic)
            if pub is None:
                pub = publishers[topic] = _publisher(session, route, codec.encoding_of(type_name))
                declared.append(pub)
            if wall0 is None:
                wall0 = now()
            due = wall0 + (log_time - origin_ns) / 1e9 / speed
            ahead.fill(due - _READ_MARGIN_S)  # read (decompress chunks) while there is slack
            _sleep_until(due)
            pub.put(data)
            stats.late_s.append(max(0.0, now() - due))
            stats.published[topic] = stats.published.get(topic, 0) + 1
            if on_published is not None:
                on_published(topic, log_time)
        stats.duration_s = 0.0 if wall0 is None else now() - wall0
    finally:
        for pub in reversed(declared):
            with contextlib.suppress(Exception):  # the session closed already
                pub.undeclare()
    return stats


_STATE_TYPE = keys.TYPES["state"]


def _publisher(session: Any, route: Route, encoding: str) -> Any:
    return session.declare_publisher(
        route.key, encoding=encoding, **route.stream.publisher_options()
    )


def _wait_matching(pub: Any, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pub.matching_status.matching:
            return True
        time.sleep(0.01)
    return timeout_s <= 0 or bool(pub.matching_status.matching)


class _ReadAhead:
    """Messages read ahead of their time, so that reading a chunk (decompressing, parsing ~1 ms)
    happens in the slack before a message is due instead of delaying it."""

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


def format_stats(stats: ReplayStats) -> str:
    """The summary ``omnisurf replay`` prints on stderr."""
    late = sorted(stats.late_s)
    p = (lambda q: late[min(len(late) - 1, int(q * len(late)))] * 1e3) if late else (lambda q: 0)
    lines = [
        f"replayed {sum(stats.published.values())} messages in {stats.duration_s:.3f} s "
        f"(schedule lateness median {p(0.5):.3f} ms, p99 {p(0.99):.3f} ms)"
    ]
    lines += [f"  published {topic}: {n}" for topic, n in sorted(stats.published.items())]
    lines += [f"  not replayed {topic}: {n}" for topic, n in sorted(stats.skipped.items())]
    return "\n".join(lines)

"""The console's Zenoh side: one session to the controller, its keys and the lease.

The console only speaks ``transport`` messages (docs/protocol.md): it subscribes to ``state``,
``status`` and ``events``, queries ``description``, ``cmd/lease`` and ``cmd/mode``, and puts
``cmd/operator`` and ``cmd/trajectory``. It never touches controller or simulator objects.

Connection state comes from the freshness of the state stream (100 Hz by default):
``connected`` while a sample arrived within ``STALE_AFTER``, ``controller absent`` before the
first one, ``lost`` after a silence; or, while the stream is silent on purpose, why (``quiet``:
``replay paused``).

Round trip: while connected, a probe every ``PING_PERIOD`` times one query through the
controller's Python handlers and back: a lease ``renew`` (for a console that holds the lease it
is the renewal it sends anyway; for one that does not it is refused with no effect). Every
answered query (mode, lease) adds its round trip to ``rtts``.

The lease (``console.lease_keeper``): the token an accepted ``acquire`` returns goes on every
command, ``holding`` is true only while the controller agrees, and this console's own secret
goes with its E-stops, resets and acquires; ``console_id`` is only the name the controller shows.

Long file: one class is the console's whole side of the protocol (its session, every key it
speaks, one sequence for all its commands, the lease on each); split up, every part would need
the session, the sequence and the lease again.
"""

from __future__ import annotations

import logging
import os
import secrets
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from console.lease_keeper import SECRET_REQUESTS, LeaseKeeper
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.session import open_session

log = logging.getLogger(__name__)

STALE_AFTER = 0.5  # state silence after which the link counts as lost [s]
QUERY_TIMEOUT = 2.0  # answer time of a query [s]
RENEW_PERIOD = 0.3  # lease renewal while holding and not streaming commands [s]
PING_PERIOD = 1.0  # round-trip probe while connected [s]
PING_TIMEOUT = 0.5  # [s]
RTT_KEPT = 30  # round trips the median is taken over

CONNECTED, ABSENT, LOST = "connected", "controller absent", "lost"


@dataclass(frozen=True, slots=True)
class Reply:
    """The outcome of a query.

    Attributes:
        ok: the controller answered and accepted.
        reason: why not (refusal text, timeout, decode error); empty when accepted.
        message: the decoded reply, or None.
        rtt: round-trip time of the query [s].
    """

    ok: bool
    reason: str
    message: Any
    rtt: float


class ControllerLink:
    """A console's connection to one controller.

    Args:
        robot: the robot name of the keys ``omnisurf/<robot>/``.
        root: the keys' root: ``keys.ROOT`` for a live robot, ``keys.REPLAY_ROOT`` to join a
            replay (``omnisurf_replay/<robot>/``).
        connect: Zenoh endpoints to connect to, e.g. ``["tcp/127.0.0.1:7447"]``.
        console_id: this console's id (default: ``console-<pid>-<random>``).
        on_state: called on a Zenoh thread with each decoded ControllerState.
    """

    def __init__(
        self,
        robot: str,
        connect: list[str],
        console_id: str | None = None,
        on_state: Callable[[Any], None] | None = None,
        config_file: str | None = None,
        root: str = keys.ROOT,
    ) -> None:
        self.robot = keys.check_name("robot name", robot)
        # ``keys.REPLAY_ROOT`` for a replay's keys (``omnisurf console --replay``): nothing of a
        # live robot is heard or reached, and a live robot's console never hears a replay.
        keys.robot_prefix(robot, root)  # refuses an unknown root
        self.root = root
        self.connect = list(connect)
        self.config_file = config_file
        self.console_id = keys.check_name(
            "console id", console_id or f"console-{os.getpid()}-{secrets.token_hex(2)}"
        )
        self.on_state = on_state
        self.state: Any = None  # newest ControllerState
        self.status: Any = None  # newest ControllerStatus
        self.events: deque[str] = deque(maxlen=20)
        self.event_count = 0  # events received so far
        self.description: Any = None
        # Why commands are refused, e.g. a replay is shown (console.replay_panel); "" allows.
        self.commands_off = ""
        # Why the state stream is silent on purpose at monotonic time [s], e.g. "replay paused"
        # (console.replay_panel): shown instead of absent or lost; "" when it is not.
        self.quiet: Callable[[float], str] | None = None
        self.last_rtt: float | None = None  # round trip of the last mode query [s]
        self.rtts: deque[float] = deque(maxlen=RTT_KEPT)  # answered queries' round trips [s]
        self._state_arrival: float | None = None
        self._lease = LeaseKeeper()  # the lease's token and this console's own secret
        self._seq = 0
        self._seq_lock = threading.Lock()
        self._last_sent = 0.0
        self._session: Any = None
        self._declared: list[Any] = []
        self._operator_pub: Any = None
        self._stop = threading.Event()
        self._renewer = threading.Thread(target=self._renew_loop, name="console-lease", daemon=True)
        self._pinger = threading.Thread(target=self._ping_loop, name="console-ping", daemon=True)

    # --- lifecycle ----------------------------------------------------------------------------

    def open(self) -> None:
        """Opens the session (peer, connecting to the controller) and declares every key."""
        s = self._session = open_session(connect=self.connect, config_file=self.config_file)
        r = self.robot
        self._declared += [
            s.declare_subscriber(keys.state(r, self.root), self._on_state),
            s.declare_subscriber(keys.status(r, self.root), self._on_status),
            s.declare_subscriber(keys.events(r, self.root), self._on_event),
        ]
        self._operator_pub = s.declare_publisher(
            keys.operator(r, self.root),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            **qos.OPERATOR.publisher_options(),
        )
        self._declared.append(self._operator_pub)
        token = keys.console_alive(r, self.console_id, self.root)
        self._declared.append(s.liveliness().declare_token(token))
        self._renewer.start()
        self._pinger.start()

    def close(self) -> None:
        """Releases the lease if held, undeclares everything and closes the session."""
        self._stop.set()
        if self._session is None:
            return
        if self.holding:
            self.lease("release", timeout=0.5)
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except Exception as exc:  # gone with the session already
                log.debug("console link: undeclare failed: %s", exc)
        self._session.close()
        self._session = None

    # --- what the controller says -------------------------------------------------------------

    @property
    def holding(self) -> bool:
        """This console holds the lease (its token, of a lease the controller still counts)."""
        return self._lease.holding

    @property
    def lease_id(self) -> str:
        """The public id of the lease this console holds; "" when it holds none."""
        return self._lease.lease_id

    def connection(self, now: float | None = None) -> str:
        """``connected``, ``controller absent`` (no state yet) or ``lost`` (state went silent);
        instead of the last two, ``quiet``'s reason when it gives one."""
        now = time.monotonic() if now is None else now
        if self._state_arrival is not None and now - self._state_arrival < STALE_AFTER:
            return CONNECTED
        reason = self.quiet(now) if self.quiet is not None else ""
        return reason or (ABSENT if self._state_arrival is None else LOST)

    def round_trip(self) -> tuple[float, float] | None:
        """(last, median) round trip of the answered queries [s], None before the first."""
        rtts = list(self.rtts)
        if not rtts:
            return None
        return rtts[-1], statistics.median(rtts)

    def ping(self, timeout: float = PING_TIMEOUT) -> float | None:
        """One round-trip probe (a lease renew); its round trip [s], or None unanswered."""
        reply = self.lease("renew", timeout=timeout)
        return reply.rtt if reply.message is not None else None

    def fetch_description(self, timeout: float = QUERY_TIMEOUT) -> Any:
        """Queries ``description``; returns the RobotDescription (also kept) or None."""
        reply = self._query(
            keys.description(self.robot, self.root),
            b"",
            None,
            t.ROBOT_DESCRIPTION,
            qos.DESCRIPTION,
            timeout,
        )
        if reply.message is not None:
            self.description = reply.message
        return reply.message

    def wait_event(self, text: str, after: int, timeout: float = 1.0) -> bool:
        """Waits until an event holding ``text`` arrives after the ``after``-th event (a value
        of ``event_count``); True if it did within ``timeout`` [s]."""
        return self.first_event(lambda e: text in e, after, timeout) is not None

    def first_event(
        self, match: Callable[[str], bool], after: int, timeout: float = 1.0
    ) -> str | None:
        """The first event (``[level] text``) after the ``after``-th one (a value of
        ``event_count``) that ``match`` accepts, waiting up to ``timeout`` [s]; None if none
        came."""
        deadline = time.monotonic() + timeout
        while True:
            new = min(self.event_count - after, len(self.events))
            if new > 0:
                found = next((e for e in list(self.events)[-new:] if match(e)), None)
                if found is not None:
                    return found
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.01)

    # --- commands -----------------------------------------------------------------------------

    def lease(self, action: str, timeout: float = QUERY_TIMEOUT) -> Reply:
        """Asks for (``acquire``), renews or gives back (``release``) the operator lease; an
        accepted acquire's token is kept (and sent with every command from then on)."""
        token = self._lease.token
        msg = operator_messages.lease_request_to_msg(
            action,
            stamp=time.monotonic(),
            seq=self._next_seq(),
            console_id=self.console_id,
            lease_token=token,
            console_secret=self._lease.secret if action == "acquire" else "",
        )
        reply = self._query(
            keys.lease(self.robot, self.root),
            codec.encode(msg),
            t.LEASE_REQUEST,
            t.LEASE_REPLY,
            qos.LEASE,
            timeout,
        )
        if reply.message is not None:
            self._lease.on_reply(action, token, reply.ok, reply.message)
        return reply

    def mode(self, request: str, timeout: float = QUERY_TIMEOUT) -> Reply:
        """Sends a ModeRequest (approach, retract, stop, teleop, auto, estop, reset, tare); an
        estop or reset carries this console's secret (only the presser may reset its stop)."""
        value = str(getattr(request, "value", request))
        msg = operator_messages.mode_request_to_msg(
            request,
            stamp=time.monotonic(),
            seq=self._next_seq(),
            console_id=self.console_id,
            lease_token=self._lease.token,
            console_secret=self._lease.secret if value in SECRET_REQUESTS else "",
        )
        reply = self._query(
            keys.mode(self.robot, self.root),
            codec.encode(msg),
            t.MODE_REQUEST,
            t.MODE_REPLY,
            qos.MODE,
            timeout,
            always=request == "estop",  # nothing may keep a stop from being sent
        )
        if reply.message is not None:
            self.last_rtt = reply.rtt
        return reply

    def send_operator(
        self, tool_xy: tuple[float, float], base: tuple[float, float, float], enable: bool
    ) -> None:
        """Puts one OperatorCommand (tool x, y [m/s]; base v_x, v_y [m/s], ω [rad/s])."""
        if self._operator_pub is None or self.commands_off:
            return
        msg = operator_messages.operator_command_to_msg(
            tool_xy,
            base,
            stamp=time.monotonic(),
            seq=self._next_seq(),
            enable=enable,
            console_id=self.console_id,
            lease_token=self._lease.token,
        )
        self._operator_pub.put(codec.encode(msg))
        self._last_sent = time.monotonic()

    def send_raster(
        self,
        width: float = 0.3,
        step_over: float = 0.03,
        passes: int = 8,
        speed: float = 0.05,
        start_direction: str = "+x",
    ) -> bool:
        """Puts a raster TrajectoryRequest for automatic mode ([m], [m], count, [m/s])."""
        return self.send_trajectory(
            "raster",
            speed,
            width=width,
            step_over=step_over,
            passes=passes,
            start_direction=start_direction,
        )

    def send_trajectory(self, kind: str, speed: float, **fields: Any) -> bool:
        """Puts a TrajectoryRequest for automatic mode
        (``operator_messages.trajectory_request_msg``); True when it left, False when commands are
        off or the session is not open. The controller answers
        with an event: ``trajectory set by console ...`` or ``trajectory refused: ...``."""
        if self.commands_off or self._session is None:
            return False
        msg = operator_messages.trajectory_request_msg(
            kind,
            speed,
            stamp=time.monotonic(),
            seq=self._next_seq(),
            console_id=self.console_id,
            lease_token=self._lease.token,
            **fields,
        )
        self._session.put(
            keys.trajectory(self.robot, self.root),
            codec.encode(msg),
            encoding=codec.encoding_of(t.TRAJECTORY_REQUEST),
            **qos.TRAJECTORY.put_options(),
        )
        self._last_sent = time.monotonic()
        return True

    def send_parameters(self, overrides: dict[str, Any], timeout: float = QUERY_TIMEOUT) -> Reply:
        """One ParameterChange query on ``cmd/params`` (dotted keys, plain values); the Reply of
        its ParameterReply."""
        msg = operator_messages.parameter_change_to_msg(
            overrides,
            stamp=time.monotonic(),
            seq=self._next_seq(),
            console_id=self.console_id,
            lease_token=self._lease.token,
        )
        return self._query(
            keys.params(self.robot, self.root),
            codec.encode(msg),
            t.PARAMETER_CHANGE,
            t.PARAMETER_REPLY,
            qos.PARAMS,
            timeout,
        )

    # --- internals ----------------------------------------------------------------------------

    def _with_token(self, payload: bytes, request_type: str | None) -> bytes:
        """A ParameterChange built elsewhere without the token (``console.tuning``) gets it."""
        token = self._lease.token
        if request_type != t.PARAMETER_CHANGE or not token:
            return payload
        msg, _ = codec.decode_safe(payload, t.PARAMETER_CHANGE)
        if msg is None or msg.lease_token:
            return payload
        msg.lease_token = token
        return bytes(codec.encode(msg))

    def _next_seq(self) -> int:
        with self._seq_lock:
            self._seq += 1
            return self._seq

    def _query(
        self,
        key: str,
        payload: bytes,
        request_type: str | None,
        reply_type: str,
        stream: qos.StreamQos,
        timeout: float,
        always: bool = False,
    ) -> Reply:
        if self._session is None:
            return Reply(False, "not connected", None, 0.0)
        off = self.commands_off and not always
        if off and key.startswith(keys.commands(self.robot, self.root)[: -len("**")]):
            return Reply(False, self.commands_off, None, 0.0)
        start = time.monotonic()
        payload = self._with_token(payload, request_type)
        options: dict[str, Any] = {"payload": payload, **stream.put_options()}
        if request_type is not None:
            options["encoding"] = codec.encoding_of(request_type)
        try:
            replies = self._session.get(key, timeout=timeout, **options)
            for reply in replies:
                rtt = time.monotonic() - start
                if reply.ok is None:
                    return Reply(False, f"error reply on {key}", None, rtt)
                msg, reason = codec.decode_sample(reply.ok, reply_type)
                if msg is None:
                    return Reply(False, reason, None, rtt)
                accepted = bool(getattr(msg, "accepted", True))
                if reply_type != t.ROBOT_DESCRIPTION:  # a large reply: not a round trip figure
                    self.rtts.append(rtt)
                return Reply(accepted, getattr(msg, "reason", ""), msg, rtt)
        except Exception as exc:  # session closing, Zenoh error: report, never raise into GUI
            return Reply(False, f"query {key} failed: {exc}", None, time.monotonic() - start)
        return Reply(False, f"no answer on {key} within {timeout:.1f} s", None, timeout)

    def _on_state(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, t.CONTROLLER_STATE)
        if msg is None:
            log.warning("console link: state refused: %s", reason)
            return
        self.state = msg
        self._state_arrival = time.monotonic()
        if self.on_state is not None:
            try:
                self.on_state(msg)
            except Exception:
                log.exception("console link: state callback failed")

    def _on_status(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATUS)
        if msg is None:
            return
        self.status = msg
        if lost := self._lease.on_status(msg):
            self.events.append(f"[warn] {lost}")

    def _on_event(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_EVENT)
        if msg is not None:
            self.events.append(f"[{msg.level}] {msg.text}")
            self.event_count += 1

    def _renew_loop(self) -> None:
        """Keeps a held lease alive while no command is streaming (the lease lapses after 1 s
        of silence)."""
        while not self._stop.wait(RENEW_PERIOD):
            if self.holding and time.monotonic() - self._last_sent > RENEW_PERIOD:
                reply = self.lease("renew", timeout=0.5)
                if reply.message is not None and not reply.ok:
                    self.events.append(f"[warn] lease lost: {reply.reason}")

    def _ping_loop(self) -> None:
        """Probes the round trip while connected (a probe to an absent controller would only
        time out)."""
        while not self._stop.wait(PING_PERIOD):
            if self.connection() == CONNECTED:
                self.ping()

"""The replayer's side of replay control over Zenoh: play, pause, speed and seek, and its status
stream (a console's side: ``transport.replay.client``).

The replayer (``omnisurf replay``) declares a queryable on ``omnisurf/<robot>/replay/control``
(ReplayControl in, ReplayReply out) and puts a ReplayStatus on ``omnisurf/<robot>/replay/status``
every ``STATUS_PERIOD`` and after every change. A console that sees the status knows that what
it shows is a recording. Neither key is under ``cmd/**``: replay control moves the replay's
clock, never a robot.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from typing import Any

from transport.replay.clock import ReplayClockError
from transport.replay.player import Replayer, ReplayPosition
from transport.wire import codec, keys, qos
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class

log = logging.getLogger(__name__)

STATUS_PERIOD = 0.2  # [s] between status samples (5 Hz)


def status_msg(p: ReplayPosition) -> Any:
    """The ReplayStatus of a replay's position."""
    return msg_class(t.REPLAY_STATUS)(
        header=header(time.monotonic()),
        file_name=p.file_name,
        position=float(p.position),
        duration=float(p.duration),
        speed=float(p.speed),
        paused=bool(p.paused),
        ended=bool(p.ended),
    )


def apply_control(replayer: Replayer, msg: Any) -> str:
    """Carries out a decoded ReplayControl on ``replayer``; returns "" or why it was refused."""
    try:
        if msg.action == "play":
            replayer.play()
        elif msg.action == "pause":
            replayer.pause()
        elif msg.action == "speed":
            replayer.set_speed(msg.value)
        elif msg.action == "seek":
            replayer.seek(msg.value)
        elif msg.action != "status":
            return f"action {msg.action!r}: allowed play, pause, speed, seek, status"
    except ReplayClockError as exc:
        return str(exc)
    return ""


class ReplayControlServer:
    """The replayer's side: the control queryable and the status publisher of ``replayer``.

    Args:
        session: the replayer's Zenoh session.
        robot: the robot name of the keys.
        replayer: the replay to control.
    """

    def __init__(self, session: Any, robot: str, replayer: Replayer) -> None:
        self.replayer = replayer
        self._lock = threading.Lock()
        self._status_lock = threading.Lock()
        self._status_pub = session.declare_publisher(
            keys.replay_status(robot),
            encoding=codec.encoding_of(t.REPLAY_STATUS),
            **qos.REPLAY_STATUS.publisher_options(),
        )
        self._queryable = session.declare_queryable(
            keys.replay_control(robot), self._on_query, complete=True
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="replay-status", daemon=True)
        replayer.on_change = self.publish_status
        self._thread.start()

    def status(self) -> Any:
        """The replay's ReplayStatus now (any thread). One at a time, so that the stamps of the
        statuses follow their positions: a console drops a status stamped before the newest."""
        with self._status_lock:
            return status_msg(self.replayer.position())

    def publish_status(self) -> None:
        """Puts the replay's status now (any thread)."""
        data = codec.encode(self.status())
        with self._lock:
            if not self._stop.is_set():
                self._status_pub.put(data)

    def close(self) -> None:
        """Stops the status stream and undeclares both keys."""
        self.replayer.on_change = None
        with self._lock:
            self._stop.set()
        self._thread.join(timeout=2.0)
        for entity in (self._queryable, self._status_pub):
            with contextlib.suppress(Exception):  # the session closed already
                entity.undeclare()

    def _run(self) -> None:
        while not self._stop.wait(STATUS_PERIOD):
            try:
                self.publish_status()
            except Exception as exc:  # the session is closing
                log.debug("replay status: %s", exc)

    def _on_query(self, query: Any) -> None:
        try:
            self._answer(query)
        except Exception:  # never into Zenoh's thread
            log.exception("replay control: query failed")

    def _answer(self, query: Any) -> None:
        payload = query.payload
        msg, reason = codec.decode_safe(
            payload if payload is not None else b"", t.REPLAY_CONTROL, query.encoding
        )
        seq = 0
        if msg is not None:
            seq = int(msg.seq)
            reason = apply_control(self.replayer, msg)
        reply = msg_class(t.REPLAY_REPLY)(
            seq=seq,
            accepted=not reason,
            reason=reason,
            status=self.status(),
        )
        try:
            query.reply(
                query.key_expr,
                codec.encode(reply),
                encoding=codec.encoding_of(t.REPLAY_REPLY),
                **qos.REPLAY_CONTROL.reply_options(),
            )
        except Exception as exc:  # the querier is gone
            log.debug("replay control: reply failed: %s", exc)

"""A console's side of replay control: ReplayControl queries to ``omnisurf/<robot>/replay/control``
and their ReplayReply (the replayer's side: ``transport.replay.control``). It imports only the
wire, so a console can drive a replay without loading the replayer.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

from transport.wire import codec, keys, qos
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class

QUERY_TIMEOUT = 2.0  # [s]


def control_msg(action: str, value: float = 0.0, *, seq: int, console_id: str = "") -> Any:
    """A ReplayControl: ``action`` play, pause, speed (``value`` the time scale), seek
    (``value`` the position [s]) or status."""
    return msg_class(t.REPLAY_CONTROL)(
        header=header(time.monotonic()),
        seq=int(seq),
        action=action,
        value=float(value),
        console_id=console_id,
    )


@dataclass(frozen=True, slots=True)
class ControlReply:
    """The replayer's answer: accepted or why not, and its status after the request (None when
    nobody answered)."""

    ok: bool
    reason: str
    status: Any


class ReplayControlClient:
    """A console's (or a test's) side: sends ReplayControl queries.

    Args:
        session: an open Zenoh session joined to the replayer.
        robot: the robot name of the keys.
        console_id: the sender's id, carried in each request.
    """

    def __init__(self, session: Any, robot: str, console_id: str = "") -> None:
        self.session = session
        self.key = keys.replay_control(robot)
        self.console_id = console_id
        self._seq = 0
        self._seq_lock = threading.Lock()

    def send(self, action: str, value: float = 0.0, timeout: float = QUERY_TIMEOUT) -> ControlReply:
        """One request (play, pause, speed, seek, status); never raises."""
        with self._seq_lock:
            self._seq += 1
            seq = self._seq
        payload = codec.encode(control_msg(action, value, seq=seq, console_id=self.console_id))
        try:
            replies = self.session.get(
                self.key,
                payload=payload,
                encoding=codec.encoding_of(t.REPLAY_CONTROL),
                timeout=timeout,
                **qos.REPLAY_CONTROL.put_options(),
            )
            for reply in replies:
                if reply.ok is None:
                    return ControlReply(False, f"error reply on {self.key}", None)
                msg, reason = codec.decode_sample(reply.ok, t.REPLAY_REPLY)
                if msg is None:
                    return ControlReply(False, reason, None)
                return ControlReply(bool(msg.accepted), msg.reason, msg.status)
        except Exception as exc:  # session closing, Zenoh error
            return ControlReply(False, f"query {self.key} failed: {exc}", None)
        return ControlReply(False, f"no replay answered on {self.key} within {timeout:.1f} s", None)

"""A std_srvs/Trigger service of the robot called through zenoh-bridge-ros2dds: a ROS service is
a Zenoh queryable on the bridge's key (CDR request in, CDR response out)."""

from __future__ import annotations

from typing import Any

from transport.wire import codec, qos, ros_messages
from transport.wire import msgtypes as t


def call_trigger(session: Any, key: str, timeout: float = 2.0) -> tuple[bool, str]:
    """Calls a std_srvs/Trigger service through the bridge (a Zenoh query); blocks up to
    ``timeout`` [s]. Returns (success, message)."""
    request = codec.encode(ros_messages.trigger_request())
    try:
        replies = list(
            session.get(key, payload=request, timeout=timeout, **qos.ROBOT_SERVICE.put_options())
        )
    except Exception as exc:  # session closing, Zenoh error
        return False, f"{key} query failed: {exc}"
    for reply in replies:
        if reply.ok is None:
            continue
        msg, reason = codec.decode_safe(reply.ok.payload, t.TRIGGER_RESPONSE)
        if msg is None:
            return False, f"{key} reply refused: {reason}"
        return ros_messages.read_trigger_response(msg)
    return False, f"{key}: no reply within {timeout:.1f} s"

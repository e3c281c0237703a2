"""The relay's commands: what it accepts from the controller and what it puts on the bridge.

Arm: ``std_msgs/Float64MultiArray`` of six joint speeds [rad/s], each clipped to the profile's
joint speed limit. Base: ``geometry_msgs/Twist`` or ``TwistStamped`` (a sample whose encoding
names one of the two is read as that type, one without an encoding as the profile's type), the
planar twist (v_x, v_y [m/s], ω [rad/s]) with its linear speed scaled down to the profile's
linear limit (direction kept) and ω clipped to the angular limit; it is always re-encoded in the
profile's type. A sample that does not decode, names another type, holds a non-finite number, has
another length or a non-zero unused twist component is refused with a reason, never raised.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from transport.wire import codec, ros_messages
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import planar_of_twist, planar_twist

ARM_JOINTS = 6
BASE_TYPES = (t.TWIST, t.TWIST_STAMPED)


@dataclass(frozen=True, slots=True)
class Accepted:
    """A command that may be forwarded.

    Attributes:
        values: the clamped values: 6 joint speeds [rad/s] or (v_x, v_y [m/s], ω [rad/s]).
        clamped: "" when nothing was clamped, else what was (for the relay's report).
    """

    values: np.ndarray
    clamped: str = ""


@dataclass(frozen=True, slots=True)
class Refused:
    """A command refused, and why."""

    reason: str


def read_arm(payload: object, encoding: object, limits: Sequence[float]) -> Accepted | Refused:
    """The arm command of a sample's payload, clipped to ``limits`` [rad/s] per joint."""
    msg, reason = codec.decode_safe(payload, t.FLOAT64_MULTI_ARRAY, encoding)
    if msg is None:
        return Refused(reason)
    try:
        q = ros_messages.read_float64_multi_array(msg, ARM_JOINTS)
    except CodecError as exc:
        return Refused(str(exc))
    except Exception as exc:  # a hostile layout must never escape
        return Refused(f"{t.FLOAT64_MULTI_ARRAY}: cannot read ({type(exc).__name__}: {exc})")
    lim = np.asarray(limits, dtype=float)
    out = np.clip(q, -lim, lim)
    if np.array_equal(out, q):
        return Accepted(q)
    over = [f"joint {i} {q[i]:+.3f} rad/s" for i in np.flatnonzero(out != q)]
    return Accepted(out, f"arm clipped to its joint speed limits: {', '.join(over)}")


def read_base(
    payload: object, encoding: object, base_type: str, linear_limit: float, angular_limit: float
) -> Accepted | Refused:
    """The base command of a sample's payload, clamped to the limits [m/s, rad/s]."""
    type_name = base_type
    try:
        named = codec.type_of_encoding(encoding)
    except CodecError as exc:
        return Refused(str(exc))
    except Exception as exc:  # an encoding object that cannot even be printed
        return Refused(f"base command: unreadable encoding ({type(exc).__name__})")
    if named is not None:
        if named not in BASE_TYPES:
            return Refused(
                f"wrong type: the payload is {named} (its encoding), expected {base_type}"
            )
        type_name = named
    msg, reason = codec.decode_safe(payload, type_name, encoding)
    if msg is None:
        return Refused(reason)
    try:
        tw = msg.twist if type_name == t.TWIST_STAMPED else msg
        six = (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z)
        if not all(math.isfinite(v) for v in six):
            return Refused(f"{type_name}: a twist component is NaN or infinite: allowed finite")
        if any(v != 0.0 for v in six[2:5]):
            return Refused(
                f"{type_name}: linear.z, angular.x, angular.y = {six[2]}, {six[3]}, {six[4]}: "
                "allowed 0 (a planar base)"
            )
        v = planar_of_twist(tw)
    except Exception as exc:  # a message of an unexpected shape must never escape
        return Refused(f"{type_name}: cannot read ({type(exc).__name__}: {exc})")
    out = v.copy()
    speed = math.hypot(out[0], out[1])
    if speed > linear_limit:
        out[:2] *= linear_limit / speed
    out[2] = min(max(out[2], -angular_limit), angular_limit)
    if np.array_equal(out, v):
        return Accepted(v)
    return Accepted(
        out,
        f"base clamped to {linear_limit} m/s, {angular_limit} rad/s: "
        f"({v[0]:+.3f}, {v[1]:+.3f}) m/s, {v[2]:+.3f} rad/s",
    )


def arm_payload(values: np.ndarray | Sequence[float]) -> bytes:
    """CDR of the arm's Float64MultiArray (what forward_velocity_controller takes)."""
    return codec.encode(ros_messages.float64_multi_array_msg(values))


def base_payload(values: np.ndarray | Sequence[float], base_type: str) -> bytes:
    """CDR of the base command in ``base_type`` (TwistStamped: stamped now, frame base_link)."""
    return codec.encode(_base_msg(values, base_type))


def _base_msg(values: np.ndarray | Sequence[float], base_type: str) -> Any:
    if base_type == t.TWIST_STAMPED:
        return ros_messages.twist_stamped_msg(values, stamp=time.time())
    return planar_twist(values)


__all__ = ["Accepted", "Refused", "arm_payload", "base_payload", "read_arm", "read_base"]

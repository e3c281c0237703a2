"""Stamps, headers and geometry messages to and from numpy.

Stamps are seconds as floats on the Python side and ``builtin_interfaces/Time`` (sec, nanosec)
in messages. Vectors are numpy arrays; quaternions in messages are (x, y, z, w).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from transport.wire.errors import CodecError
from transport.wire.msgtypes import (
    HEADER,
    POINT,
    POSE,
    QUATERNION,
    TIME,
    TWIST,
    VECTOR3,
    WRENCH,
    msg_class,
)

_INT32_MAX = 2**31 - 1


def to_time(seconds: float) -> Any:
    """A ``builtin_interfaces/Time`` from seconds [s] (rounded to the nanosecond).

    Raises:
        CodecError: ``seconds`` is not finite or outside int32 seconds (about ±68 years).
    """
    if not math.isfinite(seconds) or not -_INT32_MAX - 1 <= seconds < _INT32_MAX:
        raise CodecError(f"stamp {seconds!r} s: allowed a finite time within ±2^31 s")
    ns = round(seconds * 1e9)
    sec, nanosec = divmod(ns, 1_000_000_000)
    if sec > _INT32_MAX:
        sec, nanosec = _INT32_MAX, 999_999_999
    return msg_class(TIME)(sec=int(sec), nanosec=int(nanosec))


def seconds(time: Any) -> float:
    """Seconds [s] of a ``builtin_interfaces/Time``."""
    return time.sec + time.nanosec * 1e-9


def header(stamp: float, frame_id: str = "") -> Any:
    """A ``std_msgs/Header`` with ``stamp`` [s] and ``frame_id``."""
    return msg_class(HEADER)(stamp=to_time(stamp), frame_id=frame_id)


def vector3(v: Sequence[float] | np.ndarray) -> Any:
    """A ``geometry_msgs/Vector3`` from 3 numbers (2 numbers give z = 0)."""
    x, y, z = (*map(float, v), 0.0) if len(v) == 2 else map(float, v)
    return msg_class(VECTOR3)(x=x, y=y, z=z)


def vector3_array(m: Any) -> np.ndarray:
    """(3,) array of a Vector3 (or Point)."""
    return np.array((m.x, m.y, m.z))


def twist(linear: Sequence[float] | np.ndarray, angular: Sequence[float] | np.ndarray) -> Any:
    """A ``geometry_msgs/Twist`` from linear [m/s] and angular [rad/s] 3-vectors."""
    return msg_class(TWIST)(linear=vector3(linear), angular=vector3(angular))


def twist6(v: Sequence[float] | np.ndarray) -> Any:
    """A Twist from a (6,) [linear, angular] vector."""
    return twist(v[:3], v[3:6])


def planar_twist(v: Sequence[float] | np.ndarray) -> Any:
    """A Twist from a planar base velocity (v_x, v_y [m/s], ω [rad/s])."""
    return twist((v[0], v[1], 0.0), (0.0, 0.0, v[2]))


def planar_of_twist(t: Any) -> np.ndarray:
    """(v_x, v_y, ω) of a Twist, (3,): the other three components are dropped."""
    return np.array((t.linear.x, t.linear.y, t.angular.z))


def twist6_array(t: Any) -> np.ndarray:
    """(6,) [linear, angular] of a Twist."""
    lin, ang = t.linear, t.angular
    return np.array((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))


def wrench(w: Sequence[float] | np.ndarray) -> Any:
    """A ``geometry_msgs/Wrench`` from (6,) [force (N), torque (N·m)]."""
    return msg_class(WRENCH)(force=vector3(w[:3]), torque=vector3(w[3:6]))


def wrench_array(m: Any) -> np.ndarray:
    """(6,) [force (N), torque (N·m)] of a Wrench."""
    f, t = m.force, m.torque
    return np.array((f.x, f.y, f.z, t.x, t.y, t.z))


def quaternion_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (3, 3), w >= 0."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    return (sign * x / n, sign * y / n, sign * z / n, sign * w / n)


def matrix_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w) (normalised first).

    Raises:
        CodecError: the quaternion is zero or not finite.
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        raise CodecError(f"quaternion ({x}, {y}, {z}, {w}): allowed a finite, non-zero quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        (
            (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
        )
    )


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw about z [rad] of a quaternion (x, y, z, w) (ZYX convention)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose(T: np.ndarray) -> Any:
    """A ``geometry_msgs/Pose`` from a homogeneous transform (4, 4) [m]."""
    point, quat = _pose_parts()
    x, y, z, w = quaternion_from_matrix(T[:3, :3])
    return msg_class(POSE)(
        position=point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        orientation=quat(x=x, y=y, z=z, w=w),
    )


def pose_matrix(p: Any) -> np.ndarray:
    """Homogeneous transform (4, 4) of a Pose.

    Raises:
        CodecError: the orientation is a zero or non-finite quaternion.
    """
    o = p.orientation
    T = np.eye(4)
    T[:3, :3] = matrix_from_quaternion(o.x, o.y, o.z, o.w)
    T[:3, 3] = (p.position.x, p.position.y, p.position.z)
    return T


def planar_pose(x: float, y: float, yaw: float) -> Any:
    """A Pose on the ground plane: (x, y) [m], rotated by ``yaw`` [rad] about z."""
    point, quat = _pose_parts()
    return msg_class(POSE)(
        position=point(x=float(x), y=float(y), z=0.0),
        orientation=quat(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)),
    )


def _pose_parts() -> tuple[Any, Any]:
    return msg_class(POINT), msg_class(QUATERNION)

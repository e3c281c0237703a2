"""Builders and readers of the standard ROS 2 messages the robot gateway exchanges through
zenoh-bridge-ros2dds (UR driver and Robotnik base topics; see ``transport.wire.keys.RosTopics``).

Readers return numpy arrays in the controller's conventions; they do no unit or sign changes
beyond what their docstrings say (the F/T sign convention is the gateway's business).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import (
    header,
    planar_of_twist,
    planar_pose,
    planar_twist,
    wrench,
    wrench_array,
    yaw_of_quaternion,
)
from transport.wire.msgtypes import msg_class

UR_FT_FRAME = "tool0_controller"  # frame of /force_torque_sensor_broadcaster/wrench


def joint_state_msg(
    names: Sequence[str],
    positions: Sequence[float] | np.ndarray,
    velocities: Sequence[float] | np.ndarray = (),
    efforts: Sequence[float] | np.ndarray = (),
    *,
    stamp: float,
    frame_id: str = "",
) -> Any:
    """A ``sensor_msgs/JointState``: positions [rad], velocities [rad/s], efforts [N·m]."""
    return msg_class(t.JOINT_STATE)(
        header=header(stamp, frame_id),
        name=list(names),
        position=np.asarray(positions, dtype=np.float64),
        velocity=np.asarray(velocities, dtype=np.float64),
        effort=np.asarray(efforts, dtype=np.float64),
    )


def read_joint_state(
    msg: Any, names: Sequence[str], prefix: str = ""
) -> tuple[np.ndarray, np.ndarray]:
    """Positions [rad] and velocities [rad/s] of ``names`` (in that order) from a JointState,
    whatever order the driver published them in.

    Args:
        msg: the JointState.
        names: the joints wanted (the UR5e's six: ``controller.description.ARM_JOINTS``).
        prefix: prepended to every name (an RB-Kairos prefixes its arm joints, e.g. ``"arm_"``).

    Raises:
        CodecError: a wanted joint is missing, or the message has no velocities.
    """
    index = {n: i for i, n in enumerate(msg.name)}
    try:
        rows = [index[prefix + n] for n in names]
    except KeyError as exc:
        raise CodecError(
            f"joint_states has no joint {exc.args[0]!r}: it has {', '.join(msg.name) or 'none'}"
        ) from None
    if len(msg.velocity) != len(msg.name):
        raise CodecError(
            f"joint_states has {len(msg.velocity)} velocities for {len(msg.name)} joints: "
            "allowed one per joint"
        )
    return np.asarray(msg.position)[rows].astype(float), np.asarray(msg.velocity)[rows].astype(
        float
    )


def wrench_stamped_msg(
    w: Sequence[float] | np.ndarray, *, stamp: float, frame_id: str = UR_FT_FRAME
) -> Any:
    """A ``geometry_msgs/WrenchStamped`` from (6,) [force (N), torque (N·m)]."""
    return msg_class(t.WRENCH_STAMPED)(header=header(stamp, frame_id), wrench=wrench(w))


def read_wrench_stamped(msg: Any) -> np.ndarray:
    """(6,) [force (N), torque (N·m)] of a WrenchStamped, in its header's frame."""
    return wrench_array(msg.wrench)


def twist_stamped_msg(
    base_velocity: Sequence[float] | np.ndarray, *, stamp: float, frame_id: str = "base_link"
) -> Any:
    """A ``geometry_msgs/TwistStamped`` base command from (v_x, v_y [m/s], ω [rad/s])."""
    return msg_class(t.TWIST_STAMPED)(
        header=header(stamp, frame_id), twist=planar_twist(base_velocity)
    )


def read_twist_stamped(msg: Any) -> np.ndarray:
    """(v_x, v_y [m/s], ω [rad/s]) of a TwistStamped."""
    return planar_of_twist(msg.twist)


def odometry_msg(
    pose: Sequence[float] | np.ndarray,
    velocity: Sequence[float] | np.ndarray,
    *,
    stamp: float,
    frame_id: str = "odom",
    child_frame_id: str = "base_link",
) -> Any:
    """A ``nav_msgs/Odometry`` from a planar pose (x, y [m], yaw [rad]) in ``frame_id`` and a
    velocity (v_x, v_y [m/s], ω [rad/s]) in ``child_frame_id`` (ROS convention); covariances
    zero."""
    cls = msg_class(t.ODOMETRY)
    pose_cov = msg_class("geometry_msgs/msg/PoseWithCovariance")
    twist_cov = msg_class("geometry_msgs/msg/TwistWithCovariance")
    return cls(
        header=header(stamp, frame_id),
        child_frame_id=child_frame_id,
        pose=pose_cov(pose=planar_pose(*pose), covariance=np.zeros(36)),
        twist=twist_cov(twist=planar_twist(velocity), covariance=np.zeros(36)),
    )


def read_odometry(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """Planar pose (x, y [m], yaw [rad]) in the parent frame and velocity (v_x, v_y [m/s],
    ω [rad/s]) in the child frame (base_link) of an Odometry."""
    p = msg.pose.pose
    o = p.orientation
    yaw = yaw_of_quaternion(o.x, o.y, o.z, o.w)
    return np.array((p.position.x, p.position.y, yaw)), planar_of_twist(msg.twist.twist)


def float64_multi_array_msg(values: Sequence[float] | np.ndarray) -> Any:
    """A ``std_msgs/Float64MultiArray`` with an empty layout (what forward_velocity_controller
    takes: six joint speeds [rad/s] in the controller's joint order)."""
    layout = msg_class("std_msgs/msg/MultiArrayLayout")(dim=[], data_offset=0)
    return msg_class(t.FLOAT64_MULTI_ARRAY)(
        layout=layout, data=np.asarray(values, dtype=np.float64)
    )


def read_float64_multi_array(msg: Any, size: int | None = None) -> np.ndarray:
    """The data of a Float64MultiArray.

    Raises:
        CodecError: ``size`` is given and the data has another length.
    """
    data = np.asarray(msg.data, dtype=float)
    if size is not None and data.shape != (size,):
        raise CodecError(f"Float64MultiArray of {data.size} values: allowed {size}")
    return data


def _constants(type_name: str) -> dict[int, str]:
    consts = t.typestore().fielddefs[type_name][0]
    return {int(value): name for name, _typ, value in consts}


def robot_mode_msg(mode: int) -> Any:
    """A ``ur_dashboard_msgs/RobotMode`` (RUNNING = 7)."""
    return msg_class(t.ROBOT_MODE)(mode=int(mode))


def read_robot_mode(msg: Any) -> tuple[int, str]:
    """(mode, name) of a RobotMode, e.g. (7, "RUNNING"); unknown values are named "UNKNOWN"."""
    return int(msg.mode), _constants(t.ROBOT_MODE).get(int(msg.mode), "UNKNOWN")


def safety_mode_msg(mode: int) -> Any:
    """A ``ur_dashboard_msgs/SafetyMode`` (NORMAL = 1)."""
    return msg_class(t.SAFETY_MODE)(mode=int(mode))


def read_safety_mode(msg: Any) -> tuple[int, str]:
    """(mode, name) of a SafetyMode, e.g. (3, "PROTECTIVE_STOP")."""
    return int(msg.mode), _constants(t.SAFETY_MODE).get(int(msg.mode), "UNKNOWN")


def speed_scaling_msg(fraction: float, *, percent: bool = True) -> Any:
    """A ``std_msgs/Float64`` speed scaling; ``percent``: published ×100, as the ROS 2
    ur_controllers speed_scaling_state_broadcaster does."""
    return msg_class(t.FLOAT64)(data=float(fraction) * (100.0 if percent else 1.0))


def read_speed_scaling(msg: Any, *, percent: bool = True) -> float:
    """The speed scaling as a fraction [0, 1] of a ``std_msgs/Float64`` (``percent``: the
    value is in percent, as the ROS 2 driver publishes it; older drivers published 0..1)."""
    return float(msg.data) / (100.0 if percent else 1.0)


def trigger_request() -> Any:
    """The (empty) request of a ``std_srvs/Trigger`` service (zero_ftsensor)."""
    return msg_class(t.TRIGGER_REQUEST)(structure_needs_at_least_one_member=0)


def trigger_response(success: bool, message: str = "") -> Any:
    """A ``std_srvs/Trigger`` response."""
    return msg_class(t.TRIGGER_RESPONSE)(success=bool(success), message=message)


def read_trigger_response(msg: Any) -> tuple[bool, str]:
    """(success, message) of a Trigger response."""
    return bool(msg.success), str(msg.message)

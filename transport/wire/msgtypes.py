"""The type store: ROS 2 Jazzy's standard messages plus the project's own (``transport/wire/msg``)
and the few robot-driver types the Jazzy store lacks.

Every message type is named the ROS 2 way, ``package/msg/Type``. The project's types are in the
package ``omnisurf_msgs``; their ``.msg`` files are the single source of truth: the store is built
from them at first use.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from transport.wire.errors import CodecError

MSG_DIR = Path(__file__).with_name("msg")
PACKAGE = "omnisurf_msgs"


def _own(name: str) -> str:
    return f"{PACKAGE}/msg/{name}"


OPERATOR_COMMAND = _own("OperatorCommand")
MODE_REQUEST = _own("ModeRequest")
MODE_REPLY = _own("ModeReply")
TRAJECTORY_REQUEST = _own("TrajectoryRequest")
PARAMETER_CHANGE = _own("ParameterChange")
PARAMETER_REPLY = _own("ParameterReply")
LEASE_REQUEST = _own("LeaseRequest")
LEASE_REPLY = _own("LeaseReply")
CONTROLLER_STATE = _own("ControllerState")
CONTROLLER_STATUS = _own("ControllerStatus")
CONTROLLER_EVENT = _own("ControllerEvent")
ROBOT_DESCRIPTION = _own("RobotDescription")
SIM_TRUTH = _own("SimTruth")
REPLAY_CONTROL = _own("ReplayControl")
REPLAY_REPLY = _own("ReplayReply")
REPLAY_STATUS = _own("ReplayStatus")

# Standard types the robot gateway speaks (zenoh-bridge-ros2dds carries their DDS CDR bytes).
HEADER = "std_msgs/msg/Header"
TIME = "builtin_interfaces/msg/Time"
VECTOR3 = "geometry_msgs/msg/Vector3"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
WRENCH = "geometry_msgs/msg/Wrench"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
POSE = "geometry_msgs/msg/Pose"
POINT = "geometry_msgs/msg/Point"
QUATERNION = "geometry_msgs/msg/Quaternion"
JOINT_STATE = "sensor_msgs/msg/JointState"
ODOMETRY = "nav_msgs/msg/Odometry"
FLOAT64 = "std_msgs/msg/Float64"
BOOL = "std_msgs/msg/Bool"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
ROBOT_MODE = "ur_dashboard_msgs/msg/RobotMode"
SAFETY_MODE = "ur_dashboard_msgs/msg/SafetyMode"
TRIGGER_REQUEST = "std_srvs/srv/Trigger_Request"
TRIGGER_RESPONSE = "std_srvs/srv/Trigger_Response"

# Driver types missing from the Jazzy store, as the UR driver and std_srvs define them (constants
# of RobotMode and SafetyMode as in ur_dashboard_msgs; a ROS 2 empty request carries one byte).
_EXTERNAL = {
    ROBOT_MODE: """
int8 NO_CONTROLLER=-1
int8 DISCONNECTED=0
int8 CONFIRM_SAFETY=1
int8 BOOTING=2
int8 POWER_OFF=3
int8 POWER_ON=4
int8 IDLE=5
int8 BACKDRIVE=6
int8 RUNNING=7
int8 UPDATING_FIRMWARE=8
int8 mode
""",
    SAFETY_MODE: """
uint8 NORMAL=1
uint8 REDUCED=2
uint8 PROTECTIVE_STOP=3
uint8 RECOVERY=4
uint8 SAFEGUARD_STOP=5
uint8 SYSTEM_EMERGENCY_STOP=6
uint8 ROBOT_EMERGENCY_STOP=7
uint8 VIOLATION=8
uint8 FAULT=9
uint8 VALIDATE_JOINT_ID=10
uint8 UNDEFINED_SAFETY_MODE=11
uint8 AUTOMATIC_MODE_SAFEGUARD_STOP=12
uint8 SYSTEM_THREE_POSITION_ENABLING_STOP=13
uint8 mode
""",
    TRIGGER_REQUEST: "uint8 structure_needs_at_least_one_member\n",
    TRIGGER_RESPONSE: "bool success\nstring message\n",
}


@functools.cache
def own_type_names() -> tuple[str, ...]:
    """The project's message types, one per ``transport/msg/*.msg`` file, sorted."""
    return tuple(sorted(_own(p.stem) for p in MSG_DIR.glob("*.msg")))


@functools.cache
def typestore() -> Typestore:
    """The shared type store (built once: parsing every definition is slow): Jazzy +
    omnisurf_msgs + driver types.

    Raises:
        CodecError: a ``.msg`` file does not parse (the message names the file).
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for name, text in _EXTERNAL.items():
        # rosbags files every parsed type under .../msg/...; services keep their own name.
        (parsed,) = get_types_from_msg(text, name).values()
        types[name] = parsed
    for path in sorted(MSG_DIR.glob("*.msg")):
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), _own(path.stem)))
        except Exception as exc:  # rosbags raises its own parse errors
            raise CodecError(f"{path}: not a valid ROS 2 message definition: {exc}") from exc
    store.register(types)
    return store


def msg_class(type_name: str) -> Any:
    """The Python class of a message type (a rosbags dataclass; every field is required).

    Raises:
        CodecError: the type is unknown.
    """
    try:
        return typestore().types[type_name]
    except KeyError:
        raise CodecError(
            f"unknown message type {type_name!r}: allowed the omnisurf_msgs types "
            f"{', '.join(own_type_names())} or a ROS 2 Jazzy type such as {TWIST}"
        ) from None


def is_known(type_name: str) -> bool:
    """True when the store holds ``type_name``."""
    return type_name in typestore().types


def schema_text(type_name: str) -> str:
    """The ROS 2 message definition with its dependencies appended (what MCAP's ``ros2msg``
    schema encoding and Foxglove want).

    Raises:
        CodecError: the type is unknown.
    """
    msg_class(type_name)
    text, _md5 = typestore().generate_msgdef(type_name, ros_version=2)
    return text


def type_hash(type_name: str) -> str:
    """The ROS 2 type hash ``RIHS01_<sha256>`` (what rmw_zenoh puts in its key expressions).

    Raises:
        CodecError: the type is unknown.
    """
    msg_class(type_name)
    return typestore().hash_rihs01(type_name)

"""Every Zenoh key expression of omnisurf, as functions of the robot name, and the keys under
which zenoh-bridge-ros2dds carries the real robot's ROS 2 topics.

Project keys live under ``omnisurf/<robot>/``::

    cmd/operator   console -> controller  OperatorCommand    put, 50-100 Hz
    cmd/mode       console -> controller  ModeRequest        query, reply ModeReply
    cmd/trajectory console -> controller  TrajectoryRequest  put
    cmd/params     console -> controller  ParameterChange    query, reply ParameterReply
    cmd/lease      console -> controller  LeaseRequest       query, reply LeaseReply
    state          controller -> console  ControllerState    put, 50-100 Hz
    status         controller -> console  ControllerStatus   put, 10 Hz
    events         controller -> console  ControllerEvent    put, as they happen
    description    controller -> console  RobotDescription   queryable
    alive          controller             liveliness token
    console/<id>/alive  console           liveliness token

A replay (``omnisurf replay``) publishes under ``omnisurf_replay/<robot>/`` only (``root =
REPLAY_ROOT``), never under a live robot's keys::

    state, events, description    as above, from the recording
    replay/control console -> replayer    ReplayControl      query, reply ReplayReply
    replay/status  replayer -> console    ReplayStatus       put, 5 Hz while replaying

The bridge maps ROS topic ``/a/b`` to key ``a/b``, or ``<namespace>/a/b`` with its
``namespace`` option; a service is a queryable on the same mapping.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields

from transport.wire import msgtypes as t
from transport.wire import topics
from transport.wire.errors import KeyExprError

ROOT = "omnisurf"
# A replay (``omnisurf replay``) publishes under its own root, so that nothing it sends can be
# taken for a live robot's state, status or events, and no console joins it unless asked
# (``omnisurf console --replay``).
REPLAY_ROOT = "omnisurf_replay"
ROOTS = (ROOT, REPLAY_ROOT)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_ROS_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_name(kind: str, name: str) -> str:
    """``name`` when it can be one chunk of a key expression (robot name, console id).

    Raises:
        KeyExprError: empty, too long, or holding ``/``, wildcards or other specials.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise KeyExprError(
            f"{kind} {name!r}: allowed 1-64 characters of letters, digits, '_', '.', '-', "
            "starting with a letter or digit (no '/', '*', '$', '?', '#', spaces)"
        )
    return name


def robot_prefix(robot: str, root: str = ROOT) -> str:
    """``omnisurf/<robot>``, or a replay's ``omnisurf_replay/<robot>`` (``root=REPLAY_ROOT``)."""
    if root not in ROOTS:
        raise KeyExprError(f"key root {root!r}: allowed {', '.join(ROOTS)}")
    return f"{root}/{check_name('robot name', robot)}"


def operator(robot: str, root: str = ROOT) -> str:
    """Operator joystick commands: ``omnisurf/<robot>/cmd/operator``."""
    return f"{robot_prefix(robot, root)}/cmd/operator"


def mode(robot: str, root: str = ROOT) -> str:
    """Mode requests, E-stop and tare (queryable): ``omnisurf/<robot>/cmd/mode``."""
    return f"{robot_prefix(robot, root)}/cmd/mode"


def trajectory(robot: str, root: str = ROOT) -> str:
    """Automatic-mode trajectory: ``omnisurf/<robot>/cmd/trajectory``."""
    return f"{robot_prefix(robot, root)}/cmd/trajectory"


def params(robot: str, root: str = ROOT) -> str:
    """Parameter changes (queryable): ``omnisurf/<robot>/cmd/params``."""
    return f"{robot_prefix(robot, root)}/cmd/params"


def lease(robot: str, root: str = ROOT) -> str:
    """Operator lease (queryable): ``omnisurf/<robot>/cmd/lease``."""
    return f"{robot_prefix(robot, root)}/cmd/lease"


def commands(robot: str, root: str = ROOT) -> str:
    """Every command key of a robot: ``omnisurf/<robot>/cmd/**`` (for access control)."""
    return f"{robot_prefix(robot, root)}/cmd/**"


def state(robot: str, root: str = ROOT) -> str:
    """Per-tick controller state: ``omnisurf/<robot>/state``."""
    return f"{robot_prefix(robot, root)}/state"


def status(robot: str, root: str = ROOT) -> str:
    """10 Hz controller status: ``omnisurf/<robot>/status``."""
    return f"{robot_prefix(robot, root)}/status"


def events(robot: str, root: str = ROOT) -> str:
    """Controller events: ``omnisurf/<robot>/events``."""
    return f"{robot_prefix(robot, root)}/events"


def description(robot: str, root: str = ROOT) -> str:
    """Robot description, scenario and parameters (queryable): ``omnisurf/<robot>/description``."""
    return f"{robot_prefix(robot, root)}/description"


def alive(robot: str, root: str = ROOT) -> str:
    """The controller's liveliness token: ``omnisurf/<robot>/alive``."""
    return f"{robot_prefix(robot, root)}/alive"


def console_alive(robot: str, console_id: str, root: str = ROOT) -> str:
    """A console's liveliness token: ``omnisurf/<robot>/console/<console_id>/alive``."""
    return f"{robot_prefix(robot, root)}/console/{check_name('console id', console_id)}/alive"


def consoles_alive(robot: str, root: str = ROOT) -> str:
    """Every console's liveliness token of a robot: ``omnisurf/<robot>/console/*/alive``."""
    return f"{robot_prefix(robot, root)}/console/*/alive"


def replay_control(robot: str) -> str:
    """Play, pause, speed and seek of a running replay (queryable, not a robot command):
    ``omnisurf_replay/<robot>/replay/control``."""
    return f"{robot_prefix(robot, REPLAY_ROOT)}/replay/control"


def replay_status(robot: str) -> str:
    """A running replay's position, speed and file: ``omnisurf_replay/<robot>/replay/status``."""
    return f"{robot_prefix(robot, REPLAY_ROOT)}/replay/status"


def replay_ros(robot: str, ros_key: str) -> str:
    """A replayed ROS topic of the robot (``--robot-feedback``), under the replay's root, never
    on the bridge's key: ``omnisurf_replay/<robot>/ros/<ros_key>``, e.g. ``.../ros/joint_states``
    (``ros_key`` as ``ros_topic_key`` gives it)."""
    if not ros_key or any(c in ros_key for c in "*$?#") or ros_key.startswith("/"):
        raise KeyExprError(f"ROS key {ros_key!r}: allowed a bridge key such as joint_states")
    return f"{robot_prefix(robot, REPLAY_ROOT)}/ros/{ros_key}"


def relay_arm(robot: str, root: str = ROOT) -> str:
    """The controller's arm joint speeds to the safety relay (Float64MultiArray, 6 [rad/s]):
    ``omnisurf/<robot>/relay/arm``. Only the relay publishes on the arm's bridge key."""
    return f"{robot_prefix(robot, root)}/relay/arm"


def relay_base(robot: str, root: str = ROOT) -> str:
    """The controller's base twist to the safety relay (the profile's base command type):
    ``omnisurf/<robot>/relay/base``. Only the relay publishes on the base's bridge key."""
    return f"{robot_prefix(robot, root)}/relay/base"


def relay_alive(robot: str, root: str = ROOT) -> str:
    """The safety relay's liveliness token: ``omnisurf/<robot>/relay/alive``."""
    return f"{robot_prefix(robot, root)}/relay/alive"


def relay_events(robot: str, root: str = ROOT) -> str:
    """The safety relay's status and its reasons for stopping (ControllerEvent text):
    ``omnisurf/<robot>/relay/events``."""
    return f"{robot_prefix(robot, root)}/relay/events"


def all_status() -> str:
    """Every robot's status (discovery): ``omnisurf/*/status``."""
    return f"{ROOT}/*/status"


# Type carried on each project key, by key function name.
TYPES = {
    "operator": t.OPERATOR_COMMAND,
    "mode": t.MODE_REQUEST,
    "trajectory": t.TRAJECTORY_REQUEST,
    "params": t.PARAMETER_CHANGE,
    "lease": t.LEASE_REQUEST,
    "state": t.CONTROLLER_STATE,
    "status": t.CONTROLLER_STATUS,
    "events": t.CONTROLLER_EVENT,
    "description": t.ROBOT_DESCRIPTION,
    "replay_control": t.REPLAY_CONTROL,
    "replay_status": t.REPLAY_STATUS,
}
REPLY_TYPES = {
    "mode": t.MODE_REPLY,
    "params": t.PARAMETER_REPLY,
    "lease": t.LEASE_REPLY,
    "description": t.ROBOT_DESCRIPTION,
    "replay_control": t.REPLAY_REPLY,
}


def ros_topic_key(topic: str, namespace: str = "") -> str:
    """The Zenoh key zenoh-bridge-ros2dds uses for a ROS 2 topic or service.

    ``/a/b`` -> ``a/b``; with the bridge's ``namespace`` option ``/ns`` (or ``ns``) ->
    ``ns/a/b``.

    Raises:
        KeyExprError: the topic or namespace is not a valid ROS 2 name.
    """
    parts = _ros_parts("topic", topic)
    if not parts:
        raise KeyExprError(f"topic {topic!r}: allowed a ROS 2 name such as /joint_states")
    return "/".join(_ros_parts("namespace", namespace) + parts)


def _ros_parts(kind: str, name: str) -> list[str]:
    stripped = name.strip("/") if isinstance(name, str) else None
    if stripped is None or "//" in name:
        raise KeyExprError(f"ROS {kind} {name!r}: allowed '/'-separated ROS 2 names")
    parts = stripped.split("/") if stripped else []
    for part in parts:
        if not _ROS_NAME.fullmatch(part):
            raise KeyExprError(
                f"ROS {kind} {name!r}: component {part!r} allowed letters, digits and '_', "
                "not starting with a digit"
            )
    return parts


@dataclass(frozen=True, slots=True)
class RosTopics:
    """The real robot's ROS 2 topics and service, as zenoh-bridge-ros2dds exposes them.

    Attributes:
        namespace: the bridge's ``namespace`` option ("" for none), prefixed to every key.
        arm_command: UR joint speeds, Float64MultiArray (6) [rad/s], controller -> robot.
        joint_states: JointState [rad, rad/s], robot -> controller.
        wrench: wrist F/T, WrenchStamped (frame tool0_controller) [N, N·m], robot -> controller.
        base_command: Robotnik base command, TwistStamped [m/s, rad/s], controller -> robot.
        odometry: base odometry, Odometry (odom -> base_link), robot -> controller.
        robot_mode: ur_dashboard_msgs/RobotMode (latched), robot -> controller.
        safety_mode: ur_dashboard_msgs/SafetyMode (latched), robot -> controller.
        program_running: std_msgs/Bool (latched), true while the External Control program runs.
        speed_scaling: std_msgs/Float64 [%], robot -> controller.
        zero_ftsensor: std_srvs/Trigger service that zeroes the F/T sensor.
    """

    namespace: str = ""
    arm_command: str = topics.ARM_COMMAND
    joint_states: str = topics.JOINT_STATES
    wrench: str = topics.WRENCH
    base_command: str = topics.BASE_COMMAND
    odometry: str = topics.ODOMETRY
    robot_mode: str = topics.ROBOT_MODE
    safety_mode: str = topics.SAFETY_MODE
    program_running: str = topics.PROGRAM_RUNNING
    speed_scaling: str = topics.SPEED_SCALING
    zero_ftsensor: str = topics.ZERO_FTSENSOR

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name != "namespace":
                ros_topic_key(getattr(self, f.name), self.namespace)

    @staticmethod
    def for_base(robot_id: str, **overrides: str) -> RosTopics:
        """Topics with the Robotnik base's ``robot_id`` (default ``robot``) in its two names."""
        base = f"/{robot_id.strip('/')}/{topics.BASE_NODE}"
        return RosTopics(
            **{"base_command": f"{base}/cmd_vel", "odometry": f"{base}/odom", **overrides}
        )

    def key(self, name: str) -> str:
        """The bridge key of the topic or service field ``name`` (e.g. ``"joint_states"``)."""
        if name == "namespace" or name not in ROS_TYPES:
            raise KeyExprError(f"no ROS topic {name!r}: allowed {', '.join(ROS_TYPES)}")
        return ros_topic_key(getattr(self, name), self.namespace)

    def keys(self) -> dict[str, str]:
        """Every field name -> its bridge key."""
        return {name: self.key(name) for name in ROS_TYPES}


# ROS type on each RosTopics field (zero_ftsensor: request / response types of the service).
ROS_TYPES = {
    "arm_command": t.FLOAT64_MULTI_ARRAY,
    "joint_states": t.JOINT_STATE,
    "wrench": t.WRENCH_STAMPED,
    "base_command": t.TWIST_STAMPED,
    "odometry": t.ODOMETRY,
    "robot_mode": t.ROBOT_MODE,
    "safety_mode": t.SAFETY_MODE,
    "program_running": t.BOOL,
    "speed_scaling": t.FLOAT64,
    "zero_ftsensor": t.TRIGGER_REQUEST,
}
ROS_REPLY_TYPES = {"zero_ftsensor": t.TRIGGER_RESPONSE}

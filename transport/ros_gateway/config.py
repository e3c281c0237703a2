"""How the ROS 2 gateway robot talks to the bridge."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from transport.wire import msgtypes as t
from transport.wire.keys import RosTopics, ros_topic_key
from transport.wire.robot_profile import RobotProfile, load_profile

SAFETY_NORMAL = 1
ROBOT_RUNNING = 7


def _shipped_topics() -> RosTopics:
    return load_profile().ros_topics()


@dataclass(frozen=True, slots=True)
class RosRobotConfig:
    """How ``RosRobot`` talks to the bridge. The robot's own facts (topics, joint prefix, wrench
    sign, speed-scaling unit, base command type) come from a robot profile
    (``from_profile``); the defaults are the shipped profile's topics.

    Attributes:
        topics: topic names and the bridge's namespace.
        joint_prefix: prefix of the arm joint names in joint_states (RB-Kairos: e.g. ``arm_``).
        wrench_is_reaction: the driver reports what the tool applies to the outside (negate);
            False (the assumption, see the module docstring): it reports what the outside
            applies to the tool, as ``controller.wrench`` does.
        base_stamped: base command as TwistStamped; False: Twist (the shipped profile's
            ``cmd_vel_unstamped``).
        relay_robot: the robot name whose safety relay (``omnisurf relay``) takes the commands
            on ``omnisurf/<robot>/relay/arm`` and ``.../relay/base``; the robot is not ready
            while the relay's liveliness token is absent. None: no relay, the commands go
            straight to the bridge's keys (a bench: if this process dies, the UR's
            forward_velocity_controller keeps the last joint speeds, it has no timeout).
        base_decimation: put the base command every this many writes (5: 100 Hz at 500 Hz).
        stale_after: joint states or wrench older than this (receive time) are stale [s]...
        stale_ticks: ...once also this many reads in a row saw no new sample of them
            (``transport.ros_gateway.staleness``). Defaults 50 ms and 10 ticks: on a loaded
            2-core machine a healthy 500 Hz stream from ``omnisurf sim-gateway`` goes silent for
            long enough that tighter thresholds trip on it (``python -m bench.feedback_staleness``
            counts the false trips per threshold; docs/performance.md gives the figures); 50 ms
            of motion on stale feedback is 2.5 mm at the 0.05 m/s tool speed, less at the force
            loop's normal speeds. A stream that really stops trips within about 50 ms.
        odom_stale_after: odometry older than this is a fault [s] (odom comes at ~100 Hz).
        require_safety_mode: no safety mode received yet counts as not NORMAL.
        require_robot_mode: no robot mode received yet counts as not RUNNING.
        require_program_running: no robot_program_running received yet counts as not running.
        speed_scaling_percent: speed scaling published in percent (ROS 2 driver) or 0..1.
    """

    topics: RosTopics = field(default_factory=_shipped_topics)
    joint_prefix: str = ""
    wrench_is_reaction: bool = False
    base_stamped: bool = False
    relay_robot: str | None = None
    base_decimation: int = 5
    stale_after: float = 0.050
    stale_ticks: int = 10
    odom_stale_after: float = 0.100
    require_safety_mode: bool = True
    require_robot_mode: bool = True
    require_program_running: bool = True
    speed_scaling_percent: bool = True

    @classmethod
    def from_profile(cls, profile: RobotProfile, **overrides: Any) -> RosRobotConfig:
        """The config of a robot profile's robot; ``overrides``: other fields (staleness,
        ``relay_robot`` ...)."""
        values: dict[str, Any] = {
            "topics": profile.ros_topics(),
            "joint_prefix": profile.arm.joint_prefix,
            "wrench_is_reaction": profile.arm.wrench_sign == "reaction",
            "base_stamped": profile.base.stamped,
            "speed_scaling_percent": profile.arm.speed_scaling_unit == "percent",
        }
        return cls(**{**values, **overrides})

    @property
    def base_type(self) -> str:
        """The ROS type of the base command."""
        return t.TWIST_STAMPED if self.base_stamped else t.TWIST

    def commanded_types(self) -> dict[str, str]:
        """Bridge key -> ROS type of each command topic (the bridge's MS routes)."""
        k = self.topics.keys()
        return {k["arm_command"]: t.FLOAT64_MULTI_ARRAY, k["base_command"]: self.base_type}

    def published_types(self) -> dict[str, str]:
        """Bridge key -> ROS type of each feedback topic (the bridge's MP routes)."""
        k, tp = self.topics.keys(), self.topics
        return {
            k["joint_states"]: t.JOINT_STATE,
            k["wrench"]: t.WRENCH_STAMPED,
            k["odometry"]: t.ODOMETRY,
            k["speed_scaling"]: t.FLOAT64,
            k["robot_mode"]: t.ROBOT_MODE,
            k["safety_mode"]: t.SAFETY_MODE,
            ros_topic_key(tp.program_running, tp.namespace): t.BOOL,
        }


__all__ = ["ROBOT_RUNNING", "SAFETY_NORMAL", "RosRobotConfig"]

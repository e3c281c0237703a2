"""How the ROS 2 gateway robot talks to the bridge."""

from __future__ import annotations

from dataclasses import dataclass, field

from transport.wire.keys import RosTopics

SAFETY_NORMAL = 1
ROBOT_RUNNING = 7


@dataclass(frozen=True, slots=True)
class RosRobotConfig:
    """How ``RosRobot`` talks to the bridge.

    Attributes:
        topics: topic names and the bridge's namespace.
        joint_prefix: prefix of the arm joint names in joint_states (RB-Kairos: e.g. ``arm_``).
        wrench_is_reaction: the driver reports what the tool applies to the outside (negate);
            False (the assumption, see the module docstring): it reports what the outside
            applies to the tool, as ``controller.wrench`` does.
        base_stamped: base command as TwistStamped (``cmd_vel``); False: Twist (set
            ``topics.base_command`` to ``cmd_vel_unstamped`` too).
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
        speed_scaling_percent: speed scaling published in percent (ROS 2 driver) or 0..1.
    """

    topics: RosTopics = field(default_factory=RosTopics)
    joint_prefix: str = ""
    wrench_is_reaction: bool = False
    base_stamped: bool = True
    base_decimation: int = 5
    stale_after: float = 0.050
    stale_ticks: int = 10
    odom_stale_after: float = 0.100
    require_safety_mode: bool = True
    require_robot_mode: bool = True
    speed_scaling_percent: bool = True


__all__ = ["ROBOT_RUNNING", "SAFETY_NORMAL", "RosRobotConfig"]

"""How the ROS 2 gateway robot talks to the bridge, and the latest-value slot of each stream."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from transport.keys import RosTopics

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
        stale_after: joint states or wrench older than this are a fault [s] (5 ticks)...
        stale_ticks: ...once also this many consecutive reads saw no new sample of them (so a
            late loop thread alone, which still finds a new sample, is no fault).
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
    stale_after: float = 0.010
    stale_ticks: int = 5
    odom_stale_after: float = 0.100
    require_safety_mode: bool = True
    require_robot_mode: bool = True
    speed_scaling_percent: bool = True


class _Latest:
    """The newest value of one stream and when it arrived (controller clock)."""

    __slots__ = ("value", "arrived", "count", "seen", "idle_reads")

    def __init__(self) -> None:
        self.value: Any = None
        self.arrived = -float("inf")
        self.count = 0
        self.seen = 0  # count at the last read
        self.idle_reads = 0  # consecutive reads without a new sample

    def tick(self) -> None:
        """One read: counts reads that found no new sample."""
        self.idle_reads = 0 if self.count != self.seen else self.idle_reads + 1
        self.seen = self.count


__all__ = ["ROBOT_RUNNING", "SAFETY_NORMAL", "RosRobotConfig", "_Latest"]

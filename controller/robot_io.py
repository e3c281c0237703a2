"""What the control loop reads from and writes to a robot, and the ``Robot`` protocol.

A simulated world, the real robot's gateway and test fakes all implement ``Robot``, so the same
loop and the same law run on each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True, slots=True)
class Feedback:
    """One reading of the robot.

    Attributes:
        stamp: monotonic time of the reading [s].
        q_arm: arm joint angles [rad], (6,), in ``description.ARM_JOINTS`` order.
        qd_arm: arm joint speeds [rad/s], (6,).
        base_pose: odometry pose (x, y [m], yaw [rad]) in ``odom``, (3,).
        base_velocity: odometry twist (v_x, v_y [m/s], ω [rad/s]) in ``base_link``, (3,).
        wrench_sensor: wrist F/T reading [f (N), τ (N·m)] in tool0 about its origin, (6,), as
            ``controller.wrench`` defines the sign.
        kinematics: the forward kinematics of this reading (a
            ``controller.configuration.Configuration`` at ``q()``) when the robot computed them
            already (the simulated world's process does, while the law computes); None: the law
            runs them.
    """

    stamp: float
    q_arm: np.ndarray
    qd_arm: np.ndarray
    base_pose: np.ndarray
    base_velocity: np.ndarray
    wrench_sensor: np.ndarray
    kinematics: Any = None

    def q(self) -> np.ndarray:
        """The whole-body configuration [x, y, yaw, q_arm], (9,)."""
        return np.concatenate((self.base_pose, self.q_arm))


@dataclass(frozen=True, slots=True)
class Command:
    """A velocity command for the whole robot.

    Attributes:
        qd_arm: arm joint speeds [rad/s], (6,).
        base_velocity: base twist (v_x, v_y [m/s], ω [rad/s]) in ``base_link``, (3,).
    """

    qd_arm: np.ndarray
    base_velocity: np.ndarray

    @staticmethod
    def zero() -> Command:
        return Command(qd_arm=np.zeros(6), base_velocity=np.zeros(3))


@dataclass(frozen=True, slots=True)
class OperatorInput:
    """The operator's joystick, as received.

    Attributes:
        tool_velocity: tangential tool velocity (x, y) in the tool frame [m/s], (2,); used in
            teleoperated mode.
        base_velocity: base twist (v_x, v_y [m/s], ω [rad/s]) in base_link, (3,).
        stamp: when the operator's device sampled it, on the loop's monotonic clock [s].
        seq: sequence number, increasing; older or repeated numbers are refused.
        enabled: the deadman (enable) switch is held. False: the operator let go, and the law
            stops the tool and the base at the deadman's deceleration and pauses an approach or
            a trajectory, as it does on stale input (``controller.deadman``), whatever the
            velocities say; the sample still counts as the operator's presence.
    """

    tool_velocity: np.ndarray
    base_velocity: np.ndarray
    stamp: float
    seq: int
    enabled: bool = True

    @staticmethod
    def neutral(stamp: float = -1e9, seq: int = -1) -> OperatorInput:
        return OperatorInput(np.zeros(2), np.zeros(3), stamp, seq)


class Robot(Protocol):
    """A robot the control loop drives."""

    def read(self) -> Feedback:
        """The latest feedback."""
        ...

    def write(self, command: Command) -> None:
        """Sends a velocity command (already saturated and shaped by the law)."""
        ...

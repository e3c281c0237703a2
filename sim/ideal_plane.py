"""An ideal robot pressing its dome pad on a spring plane: the paper's "ideal robot" check.

Joint and base rates are integrated exactly (a robot that follows its references perfectly); the
plane pushes back along its normal with k × penetration through the dome's centre, as a compliant
pad would. No physics engine: this is the reference world for unit tests of the law and for the
controller benchmark. ``sim.world`` is the realistic one.
"""

from __future__ import annotations

import numpy as np

from controller.configuration import RobotModel
from controller.robot_io import Command, Feedback
from controller.spatial import cross, rot_z
from controller.wrench import tool_gravity_wrench

HOME_ARM = np.array([-0.4291, -1.6712, 2.2232, -0.552, 1.1417, -1.5708])


class SpringPlane:
    """A ``controller.robot_io.Robot`` on an infinite spring plane (lockstep: write advances dt)."""

    def __init__(
        self,
        robot: RobotModel,
        normal: np.ndarray,
        gap: float = 0.005,
        stiffness: float = 8000.0,
        q_arm: np.ndarray = HOME_ARM,
        dt: float = 0.002,
    ) -> None:
        self.robot, self.k, self.dt = robot, stiffness, dt
        self.q = np.concatenate((np.zeros(3), q_arm))
        self.t = 0.0
        self.base_velocity = np.zeros(3)
        self.tool = robot.tool
        cfg = robot.configuration(self.q)
        tip = cfg.T_odom_contact[:3, 3]
        self.normal = normal / np.linalg.norm(normal)  # pointing out of the plane, toward the tool
        # The plane passes `gap` beyond the tip along the tool axis.
        self.point = tip + gap * cfg.T_odom_contact[:3, 2]

    def force_world(self) -> tuple[np.ndarray, np.ndarray]:
        T = self.robot.configuration(self.q).T_odom_contact
        centre = T[:3, 3] - self.tool.pad_radius * T[:3, 2]  # the dome's centre behind the tip
        depth = self.tool.pad_radius - float(self.normal @ (centre - self.point))
        f = self.k * max(depth, 0.0) * self.normal
        return f, centre

    def read(self) -> Feedback:
        cfg = self.robot.configuration(self.q)
        R = cfg.R_odom_flange
        f_world, centre = self.force_world()
        f = R.T @ f_world
        r = R.T @ (centre - cfg.T_odom_flange[:3, 3])
        wrench = np.concatenate((f, cross(r, f))) + tool_gravity_wrench(R, self.tool)
        return Feedback(
            stamp=self.t,
            q_arm=self.q[3:].copy(),
            qd_arm=np.zeros(6),
            base_pose=self.q[:3].copy(),
            base_velocity=self.base_velocity.copy(),
            wrench_sensor=wrench,
        )

    def write(self, command: Command) -> None:
        v = command.base_velocity
        self.base_velocity = v.copy()
        self.q[:2] += (rot_z(self.q[2])[:2, :2] @ v[:2]) * self.dt
        self.q[2] += v[2] * self.dt
        self.q[3:] += command.qd_arm * self.dt
        self.t += self.dt

    def press_force(self) -> float:
        return float(np.linalg.norm(self.force_world()[0]))

    def tilt(self) -> float:
        z = self.robot.configuration(self.q).T_odom_contact[:3, 2]
        return float(np.arccos(np.clip(-self.normal @ z, -1.0, 1.0)))

"""The robot's kinematic configuration: the only code in omnisurf that calls pinocchio.

Velocity coordinates used by the whole controller (9 DOF):
    qd = [v_x, v_y, omega, qd_arm(6)]
where (v_x, v_y) is the base's linear velocity expressed in ``base_link`` (forward, left) [m/s],
omega the base yaw rate [rad/s] and qd_arm the UR5e joint speeds [rad/s]. Position coordinates
q = [x, y, yaw, q_arm(6)] are the base pose in the odometry frame and the arm joint angles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from controller import description

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotModel:
    """The pinocchio model of the robot description, loaded once and shared."""

    def __init__(self, mjcf_path: str | Path | None = None) -> None:
        self.path = Path(mjcf_path or description.MJCF_PATH)
        path = str(self.path)
        self.model = pin.buildModelFromMJCF(path)
        if self.model.nq != description.NQ or self.model.nv != description.NQ:
            raise ValueError(
                f"{path}: expected nq = nv = {description.NQ}, got {self.model.nq}/{self.model.nv}"
            )
        self.base_frame = self.model.getFrameId(description.BASE_FRAME)
        self.flange_frame = self.model.getFrameId(description.FLANGE_FRAME)
        self.contact_frame = self.model.getFrameId(description.CONTACT_FRAME)
        self.limits = description.joint_limits(self.path)
        self.tool = description.tool_inertial(self.path)
        # One pinocchio Data per model: a Configuration copies out what it keeps.
        self.data = self.model.createData()

    def configuration(self, q: np.ndarray) -> Configuration:
        """Runs forward kinematics at q (9,) and returns the result."""
        return Configuration(self, q)


class Configuration:
    """Forward kinematics and Jacobians at one configuration.

    Building it runs forward kinematics; every quantity the control law needs is read off it.
    """

    __slots__ = (
        "q",
        "T_odom_base",
        "T_odom_flange",
        "T_odom_contact",
        "R_base_contact",
        "p_base_contact",
        "J_base",
        "J_arm_base",
    )

    def __init__(self, robot: RobotModel, q: np.ndarray) -> None:
        model, data = robot.model, robot.data
        self.q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(model, data, self.q)
        pin.updateFramePlacements(model, data)
        oMf = data.oMf
        self.T_odom_base = oMf[robot.base_frame].homogeneous
        self.T_odom_flange = oMf[robot.flange_frame].homogeneous
        self.T_odom_contact = oMf[robot.contact_frame].homogeneous
        J_odom = pin.getFrameJacobian(model, data, robot.contact_frame, _LWA)  # (6, 9)
        R_odom_base = self.T_odom_base[:3, :3]
        R_base_odom = R_odom_base.T
        # Task twist of the contact point expressed in base_link axes.
        J = np.empty((6, 9))
        J[:3] = R_base_odom @ J_odom[:3]
        J[3:] = R_base_odom @ J_odom[3:]
        # Base velocity columns: pinocchio's base_x/base_y are odom-frame rates; ours are base_link
        # rates, (x_dot, y_dot) = R_odom_base[:2, :2] (v_x, v_y).
        J[:, :2] = J[:, :2] @ R_odom_base[:2, :2]
        self.J_base = J  # (6, 9) contact twist in base_link axes per qd
        self.J_arm_base = J[:, 3:]  # (6, 6)
        self.R_base_contact = R_base_odom @ self.T_odom_contact[:3, :3]
        self.p_base_contact = R_base_odom @ (self.T_odom_contact[:3, 3] - self.T_odom_base[:3, 3])

    @property
    def R_odom_contact(self) -> np.ndarray:
        return self.T_odom_contact[:3, :3]

    @property
    def R_odom_flange(self) -> np.ndarray:
        return self.T_odom_flange[:3, :3]

    def jacobian_tool(self) -> np.ndarray:
        """The contact twist Jacobian with rows in the tool (contact-point) frame, shape (6, 9)."""
        R_t = self.R_base_contact.T
        J = np.empty((6, 9))
        J[:3] = R_t @ self.J_base[:3]
        J[3:] = R_t @ self.J_base[3:]
        return J


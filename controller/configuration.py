"""The robot's kinematic configuration: the only code in omnisurf that calls pinocchio.

Velocity coordinates used by the whole controller (9 DOF):
    qd = [v_x, v_y, omega, qd_arm(6)]
where (v_x, v_y) is the base's linear velocity expressed in ``base_link`` (forward, left) [m/s],
omega the base yaw rate [rad/s] and qd_arm the UR5e joint speeds [rad/s]. Position coordinates
q = [x, y, yaw, q_arm(6)] are the base pose in the odometry frame and the arm joint angles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from controller import description, wrench
from controller.dexterity import ArmReach
from controller.linalg import eigh as _eigh
from controller.spatial import rot_z

_LOCAL = pin.ReferenceFrame.LOCAL
KINEMATICS_SIZE = 128  # RobotModel.kinematics_into's output


def arm_gram(J_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The eigendecomposition of J_arm J_armᵀ, J_arm = J_tool[:, 3:] (the arm's columns):
    eigenvalues ascending (6,) and eigenvectors (6, 6). With the base blocked and unit arm weights
    it is the one ``controller.redundancy.build_problem`` needs, the same numbers to the bit."""
    J_arm = J_tool[:, 3:]
    return _eigh(J_arm @ J_arm.T)


class RobotModel:
    """The pinocchio model of the robot description, loaded once and shared."""

    def __init__(self, mjcf_path: str | Path | None = None) -> None:
        self.path = Path(mjcf_path or description.MJCF_PATH)
        path = str(self.path)
        full = pin.buildModelFromMJCF(path)
        # The pad's compliance joint is physics, not kinematics: lock it at its rest position.
        locked = (
            [full.getJointId(description.PAD_JOINT)]
            if full.existJointName(description.PAD_JOINT)
            else []
        )
        self.model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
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
        # The contact frame is rigid on the flange: its relative orientation is a constant.
        q0 = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, self.data, q0)
        oMf = self.data.oMf
        R = oMf[self.flange_frame].rotation.T @ oMf[self.contact_frame].rotation
        # A coaxial tool shares the flange's axes: the wrench chain can skip the rotation.
        self.R_flange_contact = wrench.IDENTITY if np.allclose(R, np.eye(3), atol=1e-12) else R
        # The arm's planar chain (shoulder lift, elbow, wrist 1) for the dexterity assistant; at
        # the neutral configuration base_link is odom and the arm is straight.
        lift, elbow, wrist = (
            self.data.oMi[self.model.getJointId(n)].translation.copy()
            for n in description.ARM_JOINTS[1:4]
        )
        self.arm_reach = ArmReach(
            lift, float(np.linalg.norm(elbow - lift)), float(np.linalg.norm(wrist - elbow))
        )

    def configuration(self, q: np.ndarray) -> Configuration:
        """Runs forward kinematics at q (9,) and returns the result."""
        return Configuration(self, q)

    def kinematics_into(self, q: np.ndarray, out: np.ndarray) -> None:
        """The kinematics at q (9,) written flat into ``out`` (``KINEMATICS_SIZE``,), without a
        ``Configuration``: T_odom_flange (16), T_odom_contact (16), J_tool (54), row-major, and
        ``Configuration.arm_gram`` (6 + 36); ``Configuration.from_vector`` reads them back."""
        T_flange, T_contact, J = self._forward(q)
        eigvals, eigvecs = arm_gram(J)
        parts = (T_flange.ravel(), T_contact.ravel(), J.ravel(), eigvals, eigvecs.ravel())
        np.concatenate(parts, out=out)  # one copy, one call (not one assignment per slice)

    def _forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forward kinematics and the contact-point Jacobian at q: T_odom_flange, T_odom_contact
        (4, 4) and J_tool (6, 9)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        oMf = data.oMf
        T_flange = oMf[self.flange_frame].homogeneous
        T_contact = oMf[self.contact_frame].homogeneous
        # The contact twist in the contact frame's own axes (LOCAL): the tool-frame rows directly.
        J = pin.getFrameJacobian(model, data, self.contact_frame, _LOCAL)  # (6, 9)
        # Base velocity columns: pinocchio's base_x/base_y are odom-frame rates; ours are
        # base_link rates, (x_dot, y_dot) = R_odom_base[:2, :2] (v_x, v_y).
        c, s = math.cos(q[2]), math.sin(q[2])
        J[:, :2] = J[:, :2] @ np.array(((c, -s), (s, c)))
        return T_flange, T_contact, J


class Configuration:
    """Forward kinematics and Jacobians at one configuration.

    Building it runs forward kinematics and the contact-point Jacobian; every quantity the control
    law needs is read off it. Rows of ``J_tool`` are in the tool (contact-point) frame; the DLS
    solution and σ_min do not depend on the frame the rows are written in (a rotation), so the
    law works in the tool frame, where the hybrid task is defined.
    """

    __slots__ = ("q", "T_odom_flange", "T_odom_contact", "J_tool", "arm_gram")

    def __init__(self, robot: RobotModel, q: np.ndarray) -> None:
        self.q = q
        self.T_odom_flange, self.T_odom_contact, self.J_tool = robot._forward(q)
        # (eigenvalues, eigenvectors) of J_arm J_armᵀ when computed with the kinematics
        # (``RobotModel.kinematics_into``, by the process that reads the world); else None.
        self.arm_gram: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_arrays(
        cls,
        q: np.ndarray,
        T_odom_flange: np.ndarray,
        T_odom_contact: np.ndarray,
        J_tool: np.ndarray,
        arm_gram: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Configuration:
        """A configuration whose kinematics were computed elsewhere (same robot model):
        q (9,), the two poses (4, 4) and ``J_tool`` (6, 9), taken as they are; ``arm_gram``
        optional (see ``arm_gram``)."""
        cfg = cls.__new__(cls)
        cfg.q, cfg.T_odom_flange, cfg.T_odom_contact, cfg.J_tool, cfg.arm_gram = (
            q,
            T_odom_flange,
            T_odom_contact,
            J_tool,
            arm_gram,
        )
        return cfg

    @classmethod
    def from_vector(cls, q: np.ndarray, v: np.ndarray) -> Configuration:
        """The configuration at q (9,) of ``RobotModel.kinematics_into``'s output
        (``KINEMATICS_SIZE``,)."""
        return cls.from_arrays(
            q,
            v[:16].reshape(4, 4),
            v[16:32].reshape(4, 4),
            v[32:86].reshape(6, 9),
            (v[86:92], v[92:128].reshape(6, 6)),
        )

    @property
    def R_odom_contact(self) -> np.ndarray:
        return self.T_odom_contact[:3, :3]

    @property
    def R_odom_flange(self) -> np.ndarray:
        return self.T_odom_flange[:3, :3]

    @property
    def R_odom_base(self) -> np.ndarray:
        return rot_z(float(self.q[2]))

    @property
    def J_base(self) -> np.ndarray:
        """The contact twist Jacobian with rows in base_link axes (paper eq. 1), (6, 9)."""
        return np.matmul(self.R_base_contact, self.J_tool.reshape(2, 3, 9)).reshape(6, 9)

    @property
    def J_arm_tool(self) -> np.ndarray:
        """The arm columns of J_tool, (6, 6)."""
        return self.J_tool[:, 3:]

    @property
    def R_base_contact(self) -> np.ndarray:
        return self.R_odom_base.T @ self.R_odom_contact

    def jacobian_tool(self) -> np.ndarray:
        """The contact twist Jacobian with rows in the tool (contact-point) frame, (6, 9)."""
        return self.J_tool

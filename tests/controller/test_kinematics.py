"""The robot description: pinocchio, MuJoCo and UR's DH table agree; Jacobians are right."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controller import description
from controller.configuration import RobotModel

# UR's published UR5e DH table.
DH_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
DH_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
DH_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)


def dh_forward(q_arm: np.ndarray) -> np.ndarray:
    """T_base_tool0 from the standard DH convention, independent of the MJCF."""
    T = np.eye(4)
    for theta, d, a, alpha in zip(q_arm, DH_D, DH_A, DH_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(description.MJCF_PATH))
    return model, mujoco.MjData(model)


def mj_qpos(model, q: np.ndarray) -> np.ndarray:
    """MuJoCo's qpos for our q (9,): joints by name, the pad's compliance at rest."""
    qpos = np.zeros(model.nq)
    for i, name in enumerate(description.BASE_JOINTS + description.ARM_JOINTS):
        qpos[model.jnt_qposadr[model.joint(name).id]] = q[i]
    return qpos


def mj_dofs(model) -> list[int]:
    return [
        int(model.jnt_dofadr[model.joint(n).id])
        for n in description.BASE_JOINTS + description.ARM_JOINTS
    ]


def random_configurations(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.empty((n, 9))
    q[:, :2] = rng.uniform(-3.0, 3.0, (n, 2))
    q[:, 2] = rng.uniform(-np.pi, np.pi, n)
    q[:, 3:] = rng.uniform(-np.pi, np.pi, (n, 6))
    return q


def test_pinocchio_tool_pose_equals_mujoco_at_200_random_configurations(robot, mj):
    model, data = mj
    worst = 0.0
    for frame in (description.FLANGE_FRAME, description.CONTACT_FRAME):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame)
        fid = robot.model.getFrameId(frame)
        for q in random_configurations(200):
            pin.framesForwardKinematics(robot.model, robot.data, q)
            data.qpos[:] = mj_qpos(model, q)
            mujoco.mj_kinematics(model, data)
            T = robot.data.oMf[fid]
            worst = max(
                worst,
                np.abs(T.translation - data.site_xpos[site]).max(),
                np.abs(T.rotation - data.site_xmat[site].reshape(3, 3)).max(),
            )
    assert worst < 1e-9


def test_arm_chain_equals_ur5e_dh_forward_kinematics(robot):
    base = robot.model.getFrameId(description.ARM_BASE_FRAME)
    worst = 0.0
    for q in random_configurations(200, seed=1):
        pin.framesForwardKinematics(robot.model, robot.data, q)
        T = robot.data.oMf[base].inverse() * robot.data.oMf[robot.flange_frame]
        worst = max(worst, np.abs(T.homogeneous - dh_forward(q[3:])).max())
    assert worst < 1e-9


def _pose_delta(T0: np.ndarray, T1: np.ndarray) -> np.ndarray:
    """Finite displacement (translation, rotation vector), both in the odom frame, (6,)."""
    return np.concatenate((T1[:3, 3] - T0[:3, 3], pin.log3(T1[:3, :3] @ T0[:3, :3].T)))


def test_contact_jacobian_equals_finite_differences_in_base_velocity_coordinates(robot):
    h = 1e-7
    worst = 0.0
    for q in random_configurations(50, seed=2):
        cfg = robot.configuration(q)
        R_ob = cfg.R_odom_base
        J_fd = np.empty((6, 9))
        for i in range(9):
            qd = np.zeros(9)
            qd[i] = 1.0
            dq = qd.copy()
            dq[:2] = R_ob[:2, :2] @ qd[:2]  # base_link rates → odom rates
            cfg_h = robot.configuration(q + h * dq)
            delta = _pose_delta(cfg.T_odom_contact, cfg_h.T_odom_contact) / h
            J_fd[:, i] = np.concatenate((R_ob.T @ delta[:3], R_ob.T @ delta[3:]))
        worst = max(worst, np.abs(J_fd - cfg.J_base).max())
    assert worst < 1e-5


def test_contact_jacobian_equals_mujoco_jac_site(robot, mj):
    model, data = mj
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, description.CONTACT_FRAME)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    dofs = mj_dofs(model)
    worst = 0.0
    for q in random_configurations(100, seed=3):
        data.qpos[:] = mj_qpos(model, q)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        cfg = robot.configuration(q)
        R_ob = cfg.R_odom_base
        J_odom = np.vstack((R_ob @ cfg.J_base[:3], R_ob @ cfg.J_base[3:]))
        J_odom[:, :2] = J_odom[:, :2] @ R_ob[:2, :2].T  # back to odom-frame base rates
        worst = max(worst, np.abs(J_odom - np.vstack((jacp, jacr))[:, dofs]).max())
    assert worst < 1e-9


def test_tool_jacobian_rows_are_the_base_rows_rotated_into_the_tool_frame(robot):
    q = random_configurations(1, seed=4)[0]
    cfg = robot.configuration(q)
    R = cfg.R_base_contact
    J_tool = cfg.jacobian_tool()
    np.testing.assert_allclose(np.vstack((R @ J_tool[:3], R @ J_tool[3:])), cfg.J_base, atol=1e-12)


def test_description_facts_are_read_from_the_mjcf():
    tool = description.tool_inertial()
    limits = description.joint_limits()
    assert tool.mass == pytest.approx(1.2)  # spindle 1.0 kg + pad 0.2 kg
    np.testing.assert_allclose(tool.com_tool0, [0.0, 0.0, (1.0 * 0.06 + 0.2 * 0.11) / 1.2])
    np.testing.assert_allclose(tool.contact_tool0, [0.0, 0.0, 0.16])
    assert tool.pad_radius == pytest.approx(0.05)
    np.testing.assert_allclose(limits.velocity, np.pi)
    assert limits.upper[2] == pytest.approx(np.pi)  # the elbow, as ur_description limits it

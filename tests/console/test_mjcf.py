"""The console's MJCF reader and forward kinematics against a pose the controller published."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from console import mjcf

MJCF = Path(__file__).resolve().parents[2] / "controller" / "description" / "rbkairos_ur5e.xml"
# joint_positions and contact_pose of a ControllerState of the sim controller at start.
Q = [0.0, 0.0, 0.0, -0.4291, -1.6712, 2.2232, -0.552, 1.1417, -1.5708]
CONTACT = np.array([0.799995771875667, -2.5839267000501742e-06, 0.9499933672771467])


def test_forward_kinematics_reaches_the_published_contact_point() -> None:
    bodies = mjcf.parse_bodies(MJCF.read_text())
    names = [b.name for b in bodies]
    assert names[0] == "base_link" and "pad_body" in names
    poses = mjcf.forward(bodies, mjcf.state_joint_values(Q))
    T_tool = poses[names.index("tool")]
    contact = T_tool[:3, :3] @ np.array([0.0, 0.0, 0.16]) + T_tool[:3, 3]  # site contact_point
    np.testing.assert_allclose(contact, CONTACT, atol=1e-6)
    np.testing.assert_allclose(T_tool[:3, 2], [1.0, 0.0, 0.0], atol=1e-5)  # tool points +x


def test_base_joints_move_the_whole_robot() -> None:
    bodies = mjcf.parse_bodies(MJCF.read_text())
    moved = mjcf.forward(bodies, mjcf.state_joint_values([1.0, 2.0, np.pi / 2, *Q[3:]]))
    assert np.allclose(moved[0][:3, 3], [1.0, 2.0, 0.0])
    assert np.allclose(moved[0][:3, 0], [0.0, 1.0, 0.0], atol=1e-12)


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = mjcf.matrix_wxyz(mjcf.quat_matrix(*q))
        assert np.allclose(back, q) or np.allclose(back, -q)


def test_capsule_fromto_becomes_a_centred_z_axis_primitive() -> None:
    xml = (
        "<mujoco><worldbody><body name='a'><geom type='capsule' fromto='0 0 0 0.4 0 0' "
        "size='0.05'/></body></worldbody></mujoco>"
    )
    (body,) = mjcf.parse_bodies(xml)
    (g,) = body.geoms
    assert g.kind == "capsule" and np.isclose(g.size[1], 0.2)
    np.testing.assert_allclose(g.T[:3, 3], [0.2, 0.0, 0.0])
    np.testing.assert_allclose(g.T[:3, 2], [1.0, 0.0, 0.0])

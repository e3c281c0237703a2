"""The dexterity assistant: reach margin, suggested base direction, and the optional assist."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.configuration import RobotModel
from controller.dexterity import (
    Dexterity,
    DexterityParams,
    assist_base_command,
    dexterity,
    shoulder_to_wrist,
)
from controller.errors import ParameterError
from controller.modes import Mode
from controller.params import ControllerParams, with_overrides
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker, TrackerState
from tests.controller.test_tracker import approach, make_world, run

# Arm poses reaching forward-ish and down: only the elbow (and the wrist to keep the tool down)
# differs between them.
STRETCHED = np.array([0.3, -0.35, 0.15, -1.2, -1.5708, 0.0])  # elbow 0.15 rad: nearly straight
COMFORTABLE = np.array([0.3, -1.4, 1.6, -1.8, -1.5708, 0.0])
FOLDED = np.array([0.3, -2.2, 2.8, -2.2, -1.5708, 0.0])  # elbow 2.8 rad: folded back


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def _dex(robot: RobotModel, q_arm: np.ndarray, base=(0.0, 0.0, 0.0), params=None) -> Dexterity:
    q = np.concatenate((np.asarray(base, float), q_arm))
    cfg = robot.configuration(q)
    return dexterity(
        robot.arm_reach,
        q,
        cfg.T_odom_contact[:3, 3],
        robot.limits.lower,
        robot.limits.upper,
        params or DexterityParams(),
    )


def _shoulder_to_contact_xy(robot: RobotModel, q_arm: np.ndarray) -> np.ndarray:
    """Horizontal shoulder-to-contact direction in base_link (the base at the odom origin)."""
    cfg = robot.configuration(np.concatenate((np.zeros(3), q_arm)))
    rel = cfg.T_odom_contact[:2, 3] - robot.arm_reach.shoulder_base[:2]
    return rel / np.linalg.norm(rel)


def test_arm_lengths_come_from_the_description_and_match_the_ur5e(robot):
    reach = robot.arm_reach
    assert reach.upper_arm == pytest.approx(0.425, abs=1e-6)  # UR5e DH a2
    assert reach.forearm == pytest.approx(0.3922, abs=1e-6)  # UR5e DH a3
    assert shoulder_to_wrist(reach, 0.0) == pytest.approx(0.8172, abs=1e-6)
    assert shoulder_to_wrist(reach, math.pi) == pytest.approx(0.0328, abs=1e-6)


def test_stretched_arm_suggests_moving_the_base_toward_the_tool(robot):
    d = _dex(robot, STRETCHED)
    toward = _shoulder_to_contact_xy(robot, STRETCHED)
    assert d.reach_margin == pytest.approx(0.8172 - shoulder_to_wrist(robot.arm_reach, 0.15))
    assert d.reach_margin < 0.01
    assert float(np.dot(d.direction, toward)) == pytest.approx(1.0, abs=1e-9)
    assert 0.3 < d.magnitude <= 1.0


def test_folded_arm_suggests_moving_the_base_away_from_the_tool(robot):
    d = _dex(robot, FOLDED)
    toward = _shoulder_to_contact_xy(robot, FOLDED)
    assert d.reach_ratio < 0.2
    assert float(np.dot(d.direction, toward)) == pytest.approx(-1.0, abs=1e-9)
    assert 0.1 < d.magnitude <= 1.0


def test_comfortable_arm_suggests_nothing(robot):
    d = _dex(robot, COMFORTABLE)
    assert 0.35 < d.reach_ratio < 0.9
    assert d.magnitude == 0.0
    assert np.array_equal(d.direction, np.zeros(2))


def test_suggestion_is_in_base_link_whatever_the_base_pose(robot):
    at_origin = _dex(robot, STRETCHED)
    moved = _dex(robot, STRETCHED, base=(1.5, -0.7, 2.0))
    np.testing.assert_allclose(moved.direction, at_origin.direction, atol=1e-9)
    assert moved.magnitude == pytest.approx(at_origin.magnitude, abs=1e-9)


def test_joint_limit_margin_is_the_closest_joint_to_its_limit(robot):
    q = COMFORTABLE.copy()
    q[2] = robot.limits.upper[2] - 0.05  # elbow 0.05 rad from its upper limit
    assert _dex(robot, q).joint_limit_margin == pytest.approx(0.05, abs=1e-9)


def test_assist_zero_leaves_the_base_command_untouched():
    dex = Dexterity(0.005, 0.99, 1.0, np.array([0.0, 1.0]), 0.9)
    op = np.array([0.1, 0.0, 0.05])
    out = assist_base_command(op, dex, DexterityParams(assist=0.0))
    assert out is op
    np.testing.assert_array_equal(out, [0.1, 0.0, 0.05])


def test_assist_moves_the_base_command_toward_the_suggestion():
    dex = Dexterity(0.005, 0.99, 1.0, np.array([0.0, 1.0]), 0.8)
    op = np.array([0.1, 0.0, 0.05])
    out = assist_base_command(op, dex, DexterityParams(assist=0.5, assist_speed=0.1))
    np.testing.assert_allclose(out, [0.1, 0.5 * 0.8 * 0.1, 0.05])
    assert op[1] == 0.0  # the operator's command is not modified in place


def test_assist_never_moves_a_base_the_operator_does_not_drive():
    dex = Dexterity(0.005, 0.99, 1.0, np.array([0.0, 1.0]), 1.0)
    op = np.zeros(3)
    assert assist_base_command(op, dex, DexterityParams(assist=1.0)) is op


def test_dexterity_parameters_are_validated_with_their_range():
    with pytest.raises(ParameterError, match=r"dexterity.assist = 1.5: allowed \[0.0, 1.0\]"):
        with_overrides(ControllerParams(), {"dexterity.assist": 1.5})
    with pytest.raises(ParameterError, match="folded_ratio"):
        DexterityParams(folded_ratio=0.7, stretched_ratio=0.6)
    assert with_overrides(ControllerParams(), {"dexterity.assist": 0.5}).dexterity.assist == 0.5
    assert ControllerParams().dexterity.assist == 0.0  # off by default


def _drive_sideways(robot, assist: float):
    """In contact on the spring plane, the operator drives the base along +y at 0.05 m/s; the
    folded band is widened so the home pose (reach ratio 0.44) counts as folded."""
    params = with_overrides(
        ControllerParams(),
        {"dexterity.folded_ratio": 0.6, "dexterity.assist": assist},
    )
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.zeros(2), np.array([0.0, 0.05, 0.0]), t, 10_000 + i)

    state, result = run(tracker, world, state, 1.0, operator=operator)
    return state, result


def test_tracker_blends_the_suggestion_only_when_assist_is_on(robot):
    state0, off = _drive_sideways(robot, 0.0)
    state1, on = _drive_sideways(robot, 1.0)
    assert off.mode is Mode.TELEOP and on.mode is Mode.TELEOP
    direction = on.diagnostics.dexterity_direction
    assert on.diagnostics.dexterity_magnitude > 0.05
    assert "dexterity_assist" in on.diagnostics.flags
    assert "dexterity_assist" not in off.diagnostics.flags
    # Without assist the shaped command is the operator's; with it, it gains the suggestion.
    np.testing.assert_allclose(state0.base_cmd, [0.0, 0.05, 0.0], atol=1e-9)
    gained = float(np.dot(state1.base_cmd[:2] - state0.base_cmd[:2], direction))
    # assist 1 x magnitude x the default assist speed 0.05 m/s (below the shaping's limits).
    assert gained == pytest.approx(on.diagnostics.dexterity_magnitude * 0.05, rel=0.1)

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
    keep_tool_reach,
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


# --- the tool's reach (``keep_tool_reach``) ----------------------------------------------------


def _reach_dex(margin: float, stretch=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)) -> Dexterity:
    return Dexterity(margin, 0.95, 1.0, np.zeros(2), 0.0, (0.0, 0.0, 0.0), stretch)


def test_tool_stretch_predicts_the_rate_the_reach_margin_falls(robot):
    """With the base still, the margin's rate is −(twist_stretch · the tool's twist), against a
    finite difference of the kinematics, from a folded arm to a nearly straight one."""
    rng = np.random.default_rng(4)
    for q_arm in (STRETCHED, COMFORTABLE, FOLDED):
        q = np.concatenate((np.array([0.2, -0.1, 0.3]), q_arm))
        cfg = robot.configuration(q)
        dex = dexterity(
            robot.arm_reach,
            q,
            cfg.T_odom_contact[:3, 3],
            robot.limits.lower,
            robot.limits.upper,
            DexterityParams(),
            cfg.J_tool,
        )
        for _ in range(5):
            twist = rng.normal(size=6) * 0.05
            qd_arm = np.linalg.solve(cfg.J_tool[:, 3:], twist)
            h = 1e-6
            after = robot.configuration(np.concatenate((q[:3], q_arm + h * qd_arm)))
            d_after = shoulder_to_wrist(robot.arm_reach, after.q[5])
            rate = -(d_after - shoulder_to_wrist(robot.arm_reach, q[5])) / h
            predicted = -float(np.dot(dex.twist_stretch, twist))
            assert rate == pytest.approx(predicted, abs=1e-5 + 1e-3 * abs(rate))


def test_tool_reach_keeps_a_command_within_the_room_left():
    """Room 0.10 m over 0.5 s allows 0.2 m/s of stretching: a 0.1 m/s command passes whole."""
    dex = _reach_dex(0.13)
    assert keep_tool_reach((0.1, 0.05, 0.0, 0.0, 0.0), dex, 0.03, 0.5, 0.15) == (0.1, 0.05, False)
    nan = _reach_dex(float("nan"))
    assert keep_tool_reach((0.1, 0.05, 0.0, 0.0, 0.0), nan, 0.03, 0.5, 0.15) == (0.1, 0.05, False)


def test_tool_reach_takes_out_the_stretching_part_only():
    """At the floor, sliding along the stretch direction stops; sliding across it is kept, and
    so is sliding back into the workspace."""
    dex = _reach_dex(0.03, stretch=(0.6, 0.8, 0.0, 0.0, 0.0, 0.0))
    v_x, v_y, cut = keep_tool_reach((0.1, 0.0, 0.0, 0.0, 0.0), dex, 0.03, 0.5, 0.15)
    assert cut and 0.6 * v_x + 0.8 * v_y == pytest.approx(0.0, abs=1e-12)
    across = (0.8 * 0.1, -0.6 * 0.1)  # perpendicular to the stretch direction
    assert keep_tool_reach((*across, 0.0, 0.0, 0.0), dex, 0.03, 0.5, 0.15)[2] is False
    back = (-0.06, -0.08)
    assert keep_tool_reach((*back, 0.0, 0.0, 0.0), dex, 0.03, 0.5, 0.15) == (*back, False)
    # Half-way to the floor: the stretching rate allowed is the room over reach_time.
    v_x, v_y, _ = keep_tool_reach((0.1, 0.0, 0.0, 0.0, 0.0), _reach_dex(0.04), 0.03, 0.5, 0.15)
    assert (v_x, v_y) == pytest.approx((0.02, 0.0))


def test_tool_reach_counts_the_turning_that_moves_the_wrist():
    """A tool turning at φ̇y with the wrist 0.2 m behind the contact stretches the arm at
    −0.2 φ̇y: the sliding is cut to leave room for it, back into the workspace if needed (never
    faster than the tool's speed bound)."""
    dex = _reach_dex(0.04, stretch=(1.0, 0.0, 0.0, 0.0, -0.2, 0.0))
    # φ̇y = 0.5 rad/s: −0.1 m/s, this turning folds the arm.
    assert keep_tool_reach((0.1, 0.0, 0.0, 0.0, 0.5), dex, 0.03, 0.5, 0.15)[2] is False
    v_x, _, cut = keep_tool_reach((0.1, 0.0, 0.0, 0.0, -0.5), dex, 0.03, 0.5, 0.15)
    assert cut and v_x == pytest.approx(0.02 - 0.1)  # allowed 0.02 minus the turning's 0.1
    v_x, _, _ = keep_tool_reach((0.1, 0.0, 0.0, 0.0, -2.0), dex, 0.03, 0.5, 0.15)
    assert v_x == pytest.approx(-0.15)


def _slide_off(robot, keep: bool) -> tuple[float, set[str]]:
    """In contact on the spring plane, the operator holds the tool's stick along tool −y at
    0.1 m/s for 8 s, past the arm's reach: the smallest reach margin seen, and the flags."""
    params = with_overrides(ControllerParams(), {"dexterity.keep_tool_reach": keep})
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.array([0.0, -0.1]), np.zeros(3), t, 10_000 + i)

    record: list = []
    run(tracker, world, state, 8.0, operator=operator, record=record)
    assert all(r.mode is Mode.TELEOP for _, _, r in record)
    margins = [r.diagnostics.reach_margin for _, _, r in record]
    flags = {f for _, _, r in record for f in r.diagnostics.flags}
    return min(margins), flags


def test_the_tool_stick_held_never_pulls_the_arm_straight(robot):
    floor = ControllerParams().base.reach_floor
    kept, flags = _slide_off(robot, True)
    free, free_flags = _slide_off(robot, False)
    assert free < floor - 0.02  # the stick does stretch the arm past the floor
    assert kept > floor - 0.005
    assert "tool_reach_limited" in flags and "tool_reach_limited" not in free_flags

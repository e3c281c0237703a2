"""``SurfaceTracker.step`` builds ``TrackerState`` and ``Diagnostics`` positionally: their field
order is part of that code, and a step's outputs land in the fields they are named for."""

from __future__ import annotations

import numpy as np
import pytest

from controller.configuration import RobotModel
from controller.modes import Mode, Request
from controller.params import ControllerParams
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker
from controller.tracker_state import Diagnostics, TrackerState
from sim.ideal_plane import SpringPlane


def test_the_field_order_step_builds_in():
    assert TrackerState._fields == (
        "modes",
        "z_dot",
        "press_filtered",
        "axial_speed",
        "torque_xy",
        "tool_xy",
        "base_cmd",
        "qd_arm",
        "bias",
        "operator",
        "operator_refused",
        "trajectory",
        "traj_time",
        "traj_rate",
        "p_ref",
        "dexterity",
        "dexterity_due",
        "curvature",
        "drift",
        "edge",
        "normal_map",
        "kinematic",
    )
    assert Diagnostics._fields == (
        "press_force",
        "force_error",
        "wrench_contact",
        "tilt_estimate",
        "tool_twist",
        "lambda_",
        "sigma_min",
        "manipulability",
        "base_normal_scale",
        "induced_normal_speed",
        "arm_speed_scale",
        "alignment_gain",
        "trajectory_progress",
        "flags",
        "reach_margin",
        "joint_limit_margin",
        "dexterity_direction",
        "dexterity_magnitude",
        "force_drift",
    )


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def test_a_steps_outputs_land_in_their_fields(robot):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    state, requests = TrackerState(), (Request.APPROACH,)
    for i in range(1500):
        op = OperatorInput(np.array([0.02, 0.0]), np.array([0.0, 0.05, 0.0]), world.t, i + 1)
        state, result = tracker.step(state, world.read(), op, requests)
        requests = ()
        world.write(result.command)
    d = result.diagnostics
    assert result.mode is Mode.TELEOP and state.modes.mode is Mode.TELEOP
    assert state.press_filtered == d.press_force == pytest.approx(25.0, abs=1.0)
    assert d.force_error == params.force_setpoint - d.press_force
    assert state.axial_speed == d.tool_twist[2] and state.z_dot == d.tool_twist[2]
    assert list(state.tool_xy) == list(d.tool_twist[:2])
    assert state.qd_arm is result.command.qd_arm and state.base_cmd.shape == (3,)
    assert state.operator.seq == 1500 and state.operator_refused == 0
    assert state.p_ref is not None and state.p_ref.shape == (3,)
    assert state.dexterity.reach_margin == d.reach_margin and state.dexterity_due > 0
    assert d.dexterity_direction.shape == (2,) and 0.0 <= d.dexterity_magnitude <= 1.0
    assert d.force_drift == (state.drift.b_x, state.drift.b_y)
    assert isinstance(d.flags, frozenset) and 0.0 < d.arm_speed_scale <= 1.0
    assert d.lambda_ >= 0.0 and d.sigma_min > 0.0 and d.manipulability > 0.0
    assert d.base_normal_scale <= 1.0 and d.alignment_gain > 0.0 and d.trajectory_progress == 0.0

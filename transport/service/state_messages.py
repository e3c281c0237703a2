"""The per-tick ``ControllerState``, built from the controller's objects (the other controller ->
console messages, built from plain values, are ``transport.wire.controller_messages``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from controller.robot_io import Feedback
from controller.tracker import StepResult
from transport.wire import msgtypes as t
from transport.wire.geometry import header, planar_twist, pose, twist6, vector3, wrench
from transport.wire.msgtypes import msg_class

STATE_FRAME = "odom"


def step_result_to_state_msg(
    feedback: Feedback,
    result: StepResult,
    *,
    T_odom_contact: np.ndarray,
    force_setpoint: float,
    operator_base_velocity: Sequence[float] | np.ndarray | None = None,
    tick: int = 0,
    operator_sent_stamp: float = 0.0,
    operator_applied_stamp: float = 0.0,
) -> Any:
    """The ``ControllerState`` of one control tick.

    Args:
        feedback: the reading the tick used (stamp, configuration).
        result: what the tick commanded and why.
        T_odom_contact: pose of the contact point in odom (4, 4) [m], e.g.
            ``RobotModel.configuration(feedback.q()).T_odom_contact``.
        force_setpoint: the pressing-force setpoint in force [N].
        operator_base_velocity: the operator's base command as received (v_x, v_y [m/s],
            ω [rad/s]); None: zero.
        tick: ticks since the controller started.
        operator_sent_stamp: the operator command in force, its ``header.stamp`` as received
            (the console's monotonic clock) [s]; 0: none applied yet.
        operator_applied_stamp: the controller's monotonic clock at the first tick that used
            that command [s]; 0: none applied yet.
    """
    d = result.diagnostics
    cmd = result.command
    op = (0.0, 0.0, 0.0) if operator_base_velocity is None else operator_base_velocity
    return msg_class(t.CONTROLLER_STATE)(
        header=header(feedback.stamp, STATE_FRAME),
        tick=int(tick),
        mode=str(result.mode),
        fault=str(result.fault),
        press_force=float(d.press_force),
        force_setpoint=float(force_setpoint),
        wrench_contact=wrench(d.wrench_contact),
        tool_twist=twist6(d.tool_twist),
        base_command=planar_twist(cmd.base_velocity),
        operator_base_command=planar_twist(op),
        operator_sent_stamp=float(operator_sent_stamp),
        operator_applied_stamp=float(operator_applied_stamp),
        joint_positions=np.asarray(feedback.q(), dtype=np.float64),
        joint_velocity_command=np.concatenate((cmd.base_velocity, cmd.qd_arm)).astype(np.float64),
        contact_pose=pose(T_odom_contact),
        damping_lambda=float(d.lambda_),
        sigma_min=float(d.sigma_min),
        manipulability=float(d.manipulability),
        base_normal_scale=float(d.base_normal_scale),
        tilt_estimate=float(d.tilt_estimate),
        trajectory_progress=float(d.trajectory_progress),
        flags=sorted(d.flags),
        reach_margin=float(d.reach_margin),
        joint_limit_margin=float(d.joint_limit_margin),
        dexterity_direction=vector3(d.dexterity_direction),
        dexterity_magnitude=float(d.dexterity_magnitude),
    )

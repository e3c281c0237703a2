"""Controller -> console messages: the per-tick state, the 10 Hz status, events and the robot
description, built from the controller's Python objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from transport import msgtypes as t
from transport.errors import CodecError
from transport.geometry import header, planar_twist, pose, twist6, vector3, wrench
from transport.msgtypes import msg_class
from transport.robot_health import FAULT_KINDS
from transport.validate import EVENT_LEVELS, TARGETS

if TYPE_CHECKING:
    from controller.robot import Feedback
    from controller.tracker import StepResult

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


def status_msg(
    *,
    stamp: float,
    controller_id: str,
    robot: str,
    target: str,
    lease_holder: str = "",
    ticks: int = 0,
    overruns: int = 0,
    operator_refused: int = 0,
    tick_p50_us: float = 0.0,
    tick_p99_us: float = 0.0,
    loop_rate_hz: float = 0.0,
    robot_fault: str = "none",
    robot_fault_reason: str = "",
    safety_mode: str = "",
    robot_mode: str = "",
    speed_scaling: float = float("nan"),
    recording_path: str = "",
    recording_dropped: int = 0,
) -> Any:
    """A ``ControllerStatus``; ``target`` sim or ros, times [µs], rate [Hz]; ``robot_fault``
    one of ``transport.robot_health.FAULT_KINDS``, ``speed_scaling`` a fraction (NaN: none
    received).

    Raises:
        CodecError: unknown target or robot fault kind.
    """
    if target not in TARGETS:
        raise CodecError(f"target {target!r}: allowed {', '.join(TARGETS)}")
    if robot_fault not in FAULT_KINDS:
        raise CodecError(f"robot fault {robot_fault!r}: allowed {', '.join(FAULT_KINDS)}")
    return msg_class(t.CONTROLLER_STATUS)(
        header=header(stamp),
        controller_id=controller_id,
        robot=robot,
        target=target,
        lease_holder=lease_holder,
        ticks=int(ticks),
        overruns=int(overruns),
        operator_refused=int(operator_refused),
        tick_p50_us=float(tick_p50_us),
        tick_p99_us=float(tick_p99_us),
        loop_rate_hz=float(loop_rate_hz),
        robot_fault=robot_fault,
        robot_fault_reason=robot_fault_reason,
        safety_mode=safety_mode,
        robot_mode=robot_mode,
        speed_scaling=float(speed_scaling),
        recording_path=recording_path,
        recording_dropped=int(recording_dropped),
    )


def event_level(text: str) -> str:
    """The level of one of the controller's event strings: ``fault`` for faults and E-stop,
    ``warn`` for refusals, losses and give-ups, ``info`` otherwise."""
    lower = text.lower()
    if lower.startswith(("fault", "e-stop")) or "after fault" in lower:
        return "fault"
    if any(w in lower for w in ("refused", "lost", "ignored", "found no contact", "stale")):
        return "warn"
    return "info"


def event_msg(text: str, *, stamp: float, level: str | None = None) -> Any:
    """A ``ControllerEvent``; ``level`` info, warn or fault (None: ``event_level(text)``).

    Raises:
        CodecError: unknown level.
    """
    level = event_level(text) if level is None else level
    if level not in EVENT_LEVELS:
        raise CodecError(f"event level {level!r}: allowed {', '.join(EVENT_LEVELS)}")
    return msg_class(t.CONTROLLER_EVENT)(header=header(stamp), level=level, text=text)


def description_msg(
    *, stamp: float, robot: str, mjcf: str, scenario_toml: str = "", params_toml: str = ""
) -> Any:
    """A ``RobotDescription``: the MJCF text, the scenario (TOML) and the parameters (TOML)."""
    return msg_class(t.ROBOT_DESCRIPTION)(
        header=header(stamp),
        robot=robot,
        mjcf=mjcf,
        scenario_toml=scenario_toml,
        params_toml=params_toml,
    )

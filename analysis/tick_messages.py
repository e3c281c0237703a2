"""A headless run's per-tick messages, built from its run log's columns: every tick of a topic at
once through fixed CDR templates (``transport.wire.cdr_template``), whose bytes equal
``codec.encode`` of the messages built from the tick's objects
(``tests/analysis/test_to_recording.py``).

The ControllerState's strings (mode, fault, flags) fix its layout: one template per combination.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from analysis.run_log import FAULTS, FLAGS, MODES, RunLog, flag_bits
from controller.modes import Mode
from controller.robot_io import Command, Feedback
from controller.tracker import Diagnostics, StepResult
from transport.recording.sim_truth import sim_truth_msg
from transport.service.recording import tick_templates
from transport.service.state_messages import step_result_to_state_msg
from transport.wire import msgtypes as t_
from transport.wire import topics
from transport.wire.cdr_template import CdrTemplate
from transport.wire.geometry import quaternion_from_matrix
from transport.wire.operator_messages import operator_command_to_msg


def tick_messages(
    log: RunLog, rows: slice, arm_joints: Sequence[str], state_every: int, sim_truth: bool
) -> list[tuple[str, str, Sequence[bytes | None]]]:
    """The per-tick messages of a run log's rows, topic by topic in recording order:
    (topic, type, CDR bytes per row, None where a topic skips the row)."""
    c = {k: v[rows] for k, v in log.columns.items()}
    N = len(c["t"])
    stamp = c["t"]
    tick = np.arange(rows.start, rows.start + N, dtype=np.uint64)
    out: list[tuple[str, str, Sequence[bytes | None]]] = []
    if sim_truth:
        values = np.column_stack(
            [
                stamp,
                c["contact_point"],
                c["R_tool"],
                c["tip_velocity"],
                c["pad_force_world"],
                c["base_pose_true"],
                c["base_true"],
            ]
        )
        ints = np.column_stack([tick, c["pad_surface"].astype(np.int64)])
        out.append(
            (topics.SIM_TRUTH, t_.SIM_TRUTH, _truth_template().encode_many(stamp, values, ints))
        )
    out.append((topics.STATE, t_.CONTROLLER_STATE, _state_messages(c, tick, state_every)))
    op = np.column_stack([c["tool_operator"], c["base_operator"]])
    out.append(
        (
            topics.OPERATOR,
            t_.OPERATOR_COMMAND,
            _operator_template().encode_many(stamp, op, tick[:, None]),
        )
    )
    joints, wrench, odom, _, base = _per_tick_templates(tuple(arm_joints))
    qs = np.column_stack([c["q_arm"], c["qd_arm"]])
    out.append((topics.JOINT_STATES, t_.JOINT_STATE, joints.encode_many(stamp, qs)))
    out.append((topics.WRENCH, t_.WRENCH_STAMPED, wrench.encode_many(stamp, c["wrench_sensor"])))
    pose = c["base_pose_odometry"]
    yaw = pose[:, 2]
    ov = np.column_stack(
        [pose[:, 0], pose[:, 1], np.sin(yaw / 2.0), np.cos(yaw / 2.0), c["base_odometry"]]
    )
    out.append((topics.ODOMETRY, t_.ODOMETRY, odom.encode_many(stamp, ov)))
    out.append((topics.BASE_COMMAND, t_.TWIST_STAMPED, base.encode_many(stamp, c["base_command"])))
    return out


def _state_messages(
    c: Mapping[str, np.ndarray], tick: np.ndarray, every: int
) -> list[bytes | None]:
    """ControllerState of every ``every``-th row (by tick number), None for the others: one
    template per (mode, fault, flags) combination."""

    N = len(c["t"])
    out: list[bytes | None] = [None] * N
    sel = np.flatnonzero(tick % np.uint64(every) == 0)
    if sel.size == 0:
        return out
    quats = np.array([quaternion_from_matrix(R.reshape(3, 3)) for R in c["R_tool"][sel]])
    values = np.column_stack(
        [
            c["press_measured"][sel],
            c["setpoint"][sel],
            c["wrench_contact"][sel],
            c["tool_twist"][sel],
            c["base_command"][sel],
            c["base_operator"][sel],
            c["base_pose_odometry"][sel],
            c["q_arm"][sel],
            c["base_command"][sel],
            c["qd_arm_command"][sel],
            c["contact_point"][sel],
            quats,
            c["lambda"][sel],
            c["sigma_min"][sel],
            c["manipulability"][sel],
            c["base_normal_scale"][sel],
            c["tilt_estimate"][sel],
            c["trajectory_progress"][sel],
            c["reach_margin"][sel],
            c["joint_limit_margin"][sel],
            c["dexterity_direction"][sel],
            c["dexterity_magnitude"][sel],
        ]
    )
    keys = np.column_stack([c["mode"][sel], c["fault"][sel], c["flags"][sel]]).astype(np.int64)
    combos, which = np.unique(keys, axis=0, return_inverse=True)
    which = which.reshape(-1)
    for g, (mode, fault, bits) in enumerate(combos.tolist()):
        members = np.flatnonzero(which == g)
        template = _state_template(MODES[mode].value, FAULTS[fault].value, _flag_names(bits))
        encoded = template.encode_many(
            c["t"][sel][members], values[members], tick[sel][members, None]
        )
        for m, data in zip(members.tolist(), encoded, strict=True):
            out[int(sel[m])] = data
    return out


_STATE_VALUES = 56


def _state_template(mode: str, fault: str, flags: tuple[str, ...]) -> CdrTemplate:
    """The ControllerState template of one (mode, fault, flags): ``step_result_to_state_msg``
    with every number taken from the values (layout: ``_state_messages``)."""

    def build(stamp: float, v: np.ndarray, ints: Sequence[int]) -> Any:

        z6 = np.zeros(6)
        feedback = Feedback(stamp, v[23:29], z6, v[20:23], np.zeros(3), z6)
        diag = Diagnostics(
            press_force=v[0],
            force_error=0.0,
            wrench_contact=v[2:8],
            tilt_estimate=v[49],
            tool_twist=v[8:14],
            lambda_=v[45],
            sigma_min=v[46],
            manipulability=v[47],
            base_normal_scale=v[48],
            induced_normal_speed=0.0,
            arm_speed_scale=1.0,
            alignment_gain=0.0,
            trajectory_progress=v[50],
            flags=frozenset(flags),
            reach_margin=v[51],
            joint_limit_margin=v[52],
            dexterity_direction=v[53:55],
            dexterity_magnitude=v[55],
        )
        result = StepResult(Command(v[32:38], v[14:17]), Mode(mode), fault, (), diag)
        msg = step_result_to_state_msg(
            feedback,
            result,
            T_odom_contact=np.eye(4),
            force_setpoint=v[1],
            operator_base_velocity=v[17:20],
            tick=int(ints[0]),
        )
        msg.joint_velocity_command = np.asarray(v[29:38], dtype=np.float64).copy()
        p, o = msg.contact_pose.position, msg.contact_pose.orientation
        p.x, p.y, p.z = (float(x) for x in v[38:41])
        o.x, o.y, o.z, o.w = (float(x) for x in v[41:45])
        return msg

    key = (mode, fault, flags)
    template = _STATE_TEMPLATES.get(key)
    if template is None:
        template = _STATE_TEMPLATES[key] = CdrTemplate(build, _STATE_VALUES, ints=("<Q",))
    return template


_STATE_TEMPLATES: dict[tuple[str, str, tuple[str, ...]], CdrTemplate] = {}


def _flag_names(bits: int) -> tuple[str, ...]:

    return tuple(name for name in FLAGS if bits & flag_bits((name,)))


def _operator_template() -> CdrTemplate:
    return CdrTemplate(
        lambda s, v, k: operator_command_to_msg(v[:2], v[2:5], stamp=s, seq=int(k[0])),
        5,
        ints=("<Q",),
    )


def _truth_template() -> CdrTemplate:
    def build(stamp: float, v: np.ndarray, k: Sequence[int]) -> Any:
        truth = {
            "contact_point": v[1:4],
            "R_tool": v[4:13],
            "tip_velocity": v[13:16],
            "pad_force_world": v[16:19],
            "pad_surface": int(k[1]),
            "base_pose_true": v[19:22],
            "base_true": v[22:25],
        }
        msg = sim_truth_msg(stamp, int(k[0]), truth)
        msg.time = float(v[0])
        return msg

    return CdrTemplate(build, 25, ints=("<Q", "<i"))


def _per_tick_templates(arm_joints: tuple[str, ...]) -> tuple[CdrTemplate, ...]:

    return tick_templates(arm_joints)

"""A headless recording, written from the run log, holds exactly what the codec encodes from
each tick's objects: the controller state, the operator command and the simulator's truth."""

from __future__ import annotations

import numpy as np

from analysis.run_log import RunLog
from analysis.tick_messages import tick_messages
from controller.modes import Mode
from controller.robot_io import Command, Feedback
from controller.tracker import Diagnostics, StepResult
from transport.recording.sim_truth import sim_truth_msg
from transport.service import state_messages
from transport.wire import codec, operator_messages, topics
from transport.wire import msgtypes as t


def _tick(rng: np.random.Generator, i: int, mode: Mode, flags: frozenset[str]):
    stamp = 0.002 * i
    fb = Feedback(
        stamp,
        rng.normal(size=6),
        rng.normal(size=6),
        rng.normal(size=3),
        rng.normal(size=3),
        rng.normal(size=6) * 10,
    )
    diag = Diagnostics(
        press_force=24.0 + rng.normal(),
        force_error=0.5,
        wrench_contact=rng.normal(size=6),
        tilt_estimate=0.01,
        tool_twist=rng.normal(size=6),
        lambda_=0.02,
        sigma_min=0.3,
        manipulability=0.05,
        base_normal_scale=0.9,
        induced_normal_speed=0.0,
        arm_speed_scale=1.0,
        alignment_gain=2.0,
        trajectory_progress=0.25,
        flags=flags,
        reach_margin=0.2,
        joint_limit_margin=1.1,
        dexterity_direction=rng.normal(size=2),
        dexterity_magnitude=0.3,
    )
    cmd = Command(rng.normal(size=6), rng.normal(size=3))
    result = StepResult(cmd, mode, "none", (), diag)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    truth = {
        "contact_point": rng.normal(size=3),
        "R_tool": R.reshape(9),
        "tip_velocity": rng.normal(size=3),
        "pad_force_world": rng.normal(size=3),
        "pad_surface": int(i % 3) - 1,
        "base_pose_true": rng.normal(size=3),
        "base_true": rng.normal(size=3),
    }
    return fb, result, truth, rng.normal(size=2), rng.normal(size=3)


def test_messages_from_the_log_equal_the_codecs_from_the_ticks_objects() -> None:
    rng = np.random.default_rng(11)
    combos = [
        (Mode.TELEOP, frozenset()),
        (Mode.AUTO, frozenset({"base_scaled", "dexterity_assist"})),
        (Mode.TELEOP, frozenset({"contact_lost", "damping_active", "near_singularity"})),
    ]
    ticks = [_tick(rng, i, *combos[i % 3]) for i in range(9)]
    log = RunLog(n=9)
    for fb, result, truth, tool, base in ticks:
        log.record(fb, result, base, 25.0, truth, tool)
    by_topic = {topic: msgs for topic, _, msgs in tick_messages(log, slice(0, 9), ARM, 1, True)}
    for i, (fb, result, truth, tool, base) in enumerate(ticks):
        T = np.eye(4)
        T[:3, :3] = truth["R_tool"].reshape(3, 3)
        T[:3, 3] = truth["contact_point"]
        state = state_messages.step_result_to_state_msg(
            fb, result, T_odom_contact=T, force_setpoint=25.0, operator_base_velocity=base, tick=i
        )
        assert by_topic[topics.STATE][i] == bytes(codec.encode(state)), i
        op = operator_messages.operator_command_to_msg(tool, base, stamp=fb.stamp, seq=i)
        assert by_topic[topics.OPERATOR][i] == bytes(codec.encode(op)), i
        sim = sim_truth_msg(fb.stamp, i, truth)
        assert by_topic[topics.SIM_TRUTH][i] == bytes(codec.encode(sim)), i
    decoded = codec.decode(by_topic[topics.STATE][4], t.CONTROLLER_STATE)
    assert decoded.flags == ["base_scaled", "dexterity_assist"] and decoded.mode == "auto"


def test_state_every_n_ticks_leaves_the_others_out() -> None:
    rng = np.random.default_rng(2)
    log = RunLog(n=10)
    for i in range(10):
        fb, result, truth, tool, base = _tick(rng, i, Mode.TELEOP, frozenset())
        log.record(fb, result, base, 25.0, truth, tool)
    by_topic = {topic: msgs for topic, _, msgs in tick_messages(log, slice(0, 10), ARM, 4, False)}
    assert topics.SIM_TRUTH not in by_topic
    assert [m is not None for m in by_topic[topics.STATE]] == [i % 4 == 0 for i in range(10)]


ARM = tuple(f"joint{k}" for k in range(6))


def test_the_log_row_puts_each_value_in_its_column() -> None:
    rng = np.random.default_rng(5)
    fb, result, truth, tool, base = _tick(rng, 3, Mode.AUTO, frozenset({"base_scaled"}))
    log = RunLog(n=2)
    log.record(fb, result, base, 25.0, truth, tool)
    d, c = result.diagnostics, {k: v[0] for k, v in log.columns.items()}
    expected = {
        "t": fb.stamp, "mode": 3, "setpoint": 25.0, "press_measured": d.press_force,
        "tilt_estimate": d.tilt_estimate, "tool_velocity_cmd": d.tool_twist[:2],
        "tool_rate_cmd": d.tool_twist[3:5], "torque_contact": d.wrench_contact[3:5],
        "trajectory_progress": d.trajectory_progress, "base_operator": base,
        "base_command": result.command.base_velocity, "base_odometry": fb.base_velocity,
        "lambda": d.lambda_, "sigma_min": d.sigma_min, "manipulability": d.manipulability,
        "base_normal_scale": d.base_normal_scale, "fault": 0, "q_arm": fb.q_arm,
        "qd_arm": fb.qd_arm, "base_pose_odometry": fb.base_pose, "wrench_sensor": fb.wrench_sensor,
        "wrench_contact": d.wrench_contact, "tool_twist": d.tool_twist,
        "qd_arm_command": result.command.qd_arm, "tool_operator": tool,
        "reach_margin": d.reach_margin, "joint_limit_margin": d.joint_limit_margin,
        "dexterity_direction": d.dexterity_direction, "dexterity_magnitude": d.dexterity_magnitude,
        **truth,
    }  # fmt: skip
    assert Mode.AUTO is list(Mode)[3]
    for name, value in expected.items():
        np.testing.assert_array_equal(c[name], value, err_msg=name)
    assert log.flag("base_scaled")[0] and not log.flag("contact_lost")[0]
    assert log.rows == 1 and not log["press_true"].any()  # derived by finalize, not recorded

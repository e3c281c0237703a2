"""The converters between the controller's Python objects and the messages."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from controller.description import ARM_JOINTS
from controller.modes import Request
from controller.params import ControllerParams, with_overrides
from controller.raster import Raster, RasterParams
from controller.spiral import Spiral, SpiralParams
from transport.service import operator_requests, state_messages
from transport.wire import codec, controller_messages, operator_messages, ros_messages
from transport.wire import msgtypes as t
from transport.wire import ros_messages as ros
from transport.wire.errors import CodecError
from transport.wire.geometry import (
    matrix_from_quaternion,
    pose,
    pose_matrix,
    quaternion_from_matrix,
    seconds,
    to_time,
)
from transport.wire.operator_messages import toml_value


def _through_wire(msg: object) -> object:
    decoded, reason = codec.decode_safe(codec.encode(msg), msg.__msgtype__)
    assert reason == ""
    return decoded


def test_operator_command_to_operator_input() -> None:
    msg = operator_messages.operator_command_to_msg(
        (0.05, -0.02), (0.2, 0.1, 0.3), stamp=100.25, seq=42, console_id="c1"
    )
    op = operator_requests.msg_to_operator_input(_through_wire(msg), clock_offset=-99.0)
    np.testing.assert_allclose(op.tool_velocity, (0.05, -0.02))
    np.testing.assert_allclose(op.base_velocity, (0.2, 0.1, 0.3))
    assert op.stamp == pytest.approx(1.25)
    assert op.seq == 42
    released = operator_messages.operator_command_to_msg(
        (0.05, 0), (0.2, 0, 0), stamp=1, seq=43, enable=False
    )
    op = operator_requests.msg_to_operator_input(_through_wire(released))
    assert not op.tool_velocity.any() and not op.base_velocity.any()
    assert op.seq == 43
    assert not op.enabled  # the law's deadman stop and hold-to-run see the release
    assert operator_requests.msg_to_operator_input(_through_wire(msg)).enabled


@pytest.mark.parametrize("request_", [*Request, "tare"])
def test_mode_requests(request_: Request | str) -> None:
    msg = _through_wire(
        operator_messages.mode_request_to_msg(request_, stamp=1.0, seq=3, console_id="c")
    )
    assert operator_requests.msg_to_request(msg) == request_
    reply = _through_wire(operator_messages.mode_reply(3, True, "", "teleop"))
    assert (reply.seq, reply.accepted, reply.mode) == (3, True, "teleop")


def test_unknown_mode_request_raises() -> None:
    with pytest.raises(CodecError, match="allowed approach"):
        operator_messages.mode_request_to_msg("jump", stamp=1.0, seq=1)


def test_trajectories() -> None:
    raster = RasterParams(width=0.6, step_over=0.05, passes=5, speed=0.05, start_direction="-y")
    traj = operator_requests.msg_to_trajectory(
        _through_wire(operator_requests.trajectory_request_to_msg(raster, stamp=1, seq=1))
    )
    assert isinstance(traj, Raster) and traj.params == raster
    spiral = SpiralParams(pitch=0.04, outer_radius=0.2, speed=0.05, direction="cw")
    traj = operator_requests.msg_to_trajectory(
        _through_wire(operator_requests.trajectory_request_to_msg(spiral, stamp=1, seq=2))
    )
    assert isinstance(traj, Spiral) and traj.params == spiral
    msg = operator_requests.trajectory_request_to_msg(raster, stamp=1, seq=3)
    msg.width = 9.0
    with pytest.raises(CodecError, match="width"):
        operator_requests.msg_to_trajectory(msg)


def test_parameter_change_feeds_with_overrides() -> None:
    overrides = {"admittance.damping": 70.0, "weights": "shared_base", "task_dims": 5}
    msg = _through_wire(operator_messages.parameter_change_to_msg(overrides, stamp=1.0, seq=1))
    back = operator_messages.msg_to_overrides(msg)
    assert back == overrides
    params = with_overrides(ControllerParams(), back)
    assert params.admittance.damping == 70.0 and params.task_dims == 5
    reply = _through_wire(
        operator_messages.parameter_reply(False, "admittance.damping = -1: allowed ...")
    )
    assert not reply.accepted and "allowed" in reply.reason


@settings(max_examples=50, deadline=None)
@given(
    st.one_of(
        st.booleans(),
        st.integers(-(2**62), 2**62),
        st.floats(allow_nan=False),
        st.text(st.characters(blacklist_categories=("Cs",)), max_size=20),
        st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=9),
    )
)
@example("\x7f")  # DEL: valid JSON unescaped, not valid TOML
def test_toml_values_round_trip(value: object) -> None:
    msg = operator_messages.parameter_change_to_msg({"k": value}, stamp=0.0, seq=0)
    assert operator_messages.msg_to_overrides(msg) == {"k": value}
    assert isinstance(toml_value(value), str)


def test_lease_messages() -> None:
    msg = _through_wire(
        operator_messages.lease_request_to_msg("acquire", stamp=1, seq=1, console_id="c1")
    )
    assert (msg.action, msg.console_id) == ("acquire", "c1")
    assert _through_wire(operator_messages.lease_reply(True, holder="c1")).holder == "c1"
    with pytest.raises(CodecError, match="acquire, renew, release"):
        operator_messages.lease_request_to_msg("steal", stamp=1, seq=1, console_id="c1")


def test_step_result_to_state_msg_from_a_real_tick() -> None:
    from controller.configuration import RobotModel
    from controller.tracker import SurfaceTracker, TrackerState
    from sim.ideal_plane import SpringPlane

    robot = RobotModel()
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    tracker = SurfaceTracker(robot=robot)
    fb = world.read()
    _state, result = tracker.step(TrackerState(), fb, None, (Request.APPROACH,))
    T = robot.configuration(fb.q()).T_odom_contact
    msg = state_messages.step_result_to_state_msg(
        fb,
        result,
        T_odom_contact=T,
        force_setpoint=tracker.params.force_setpoint,
        operator_base_velocity=(0.1, 0.0, 0.0),
        tick=1,
    )
    back = _through_wire(msg)
    assert back.mode == "approach" and back.fault == "none"
    np.testing.assert_allclose(back.joint_positions, fb.q())
    expected = np.concatenate((result.command.base_velocity, result.command.qd_arm))
    np.testing.assert_allclose(back.joint_velocity_command, expected)
    np.testing.assert_allclose(pose_matrix(back.contact_pose), T, atol=1e-12)
    assert back.operator_base_command.linear.x == 0.1
    assert back.tool_twist.linear.z == pytest.approx(result.diagnostics.tool_twist[2])
    assert back.flags == sorted(result.diagnostics.flags)
    assert back.header.frame_id == "odom" and seconds(back.header.stamp) == pytest.approx(fb.stamp)


def test_status_event_description() -> None:
    status = _through_wire(
        controller_messages.status_msg(
            stamp=1.0, controller_id="ctl-1", robot="rb1", target="sim", ticks=5
        )
    )
    assert status.ticks == 5 and status.target == "sim"
    with pytest.raises(CodecError, match="sim, ros"):
        controller_messages.status_msg(stamp=1.0, controller_id="x", robot="rb1", target="mars")
    for text, level in (
        ("E-STOP: all motion stopped; reset to continue", "fault"),
        ("fault force_limit: pressing 61.0 N > limit 60.0 N; protective retract", "fault"),
        ("request approach refused: stopped after estop; reset first", "warn"),
        ("contact established at 5.2 N; mode teleop", "info"),
    ):
        assert _through_wire(controller_messages.event_msg(text, stamp=2.0)).level == level
    d = _through_wire(controller_messages.description_msg(stamp=0.0, robot="rb1", mjcf="<mujoco/>"))
    assert d.mjcf == "<mujoco/>"


def test_joint_state_reader_orders_by_name_with_prefix() -> None:
    arm = [f"arm_{n}" for n in reversed(ARM_JOINTS)]
    js = _through_wire(
        ros_messages.joint_state_msg(["gripper", *arm], np.arange(7.0), -np.arange(7.0), stamp=1.0)
    )
    q, qd = ros_messages.read_joint_state(js, ARM_JOINTS, prefix="arm_")
    np.testing.assert_allclose(q, [6, 5, 4, 3, 2, 1])
    np.testing.assert_allclose(qd, [-6, -5, -4, -3, -2, -1])
    with pytest.raises(CodecError, match="no joint 'shoulder_pan_joint'"):
        ros_messages.read_joint_state(js, ARM_JOINTS)


def test_ros_readers() -> None:
    w = np.array((1.0, 2.0, 3.0, 0.1, 0.2, 0.3))
    np.testing.assert_allclose(
        ros_messages.read_wrench_stamped(
            _through_wire(ros_messages.wrench_stamped_msg(w, stamp=1))
        ),
        w,
    )
    v = (0.3, -0.2, 0.5)
    assert _through_wire(ros_messages.twist_stamped_msg(v, stamp=1)).header.frame_id == "base_link"
    np.testing.assert_allclose(
        ros_messages.read_twist_stamped(_through_wire(ros_messages.twist_stamped_msg(v, stamp=1))),
        v,
    )
    p, vel = ros_messages.read_odometry(
        _through_wire(ros_messages.odometry_msg((1, 2, 3.0), v, stamp=1))
    )
    np.testing.assert_allclose(p, (1, 2, 3.0))
    np.testing.assert_allclose(vel, v)
    a = _through_wire(ros_messages.float64_multi_array_msg(np.arange(6.0)))
    np.testing.assert_allclose(ros_messages.read_float64_multi_array(a, 6), np.arange(6.0))
    with pytest.raises(CodecError, match="allowed 9"):
        ros_messages.read_float64_multi_array(a, 9)
    assert ros_messages.read_robot_mode(_through_wire(ros.robot_mode_msg(7))) == (7, "RUNNING")
    assert ros_messages.read_robot_mode(_through_wire(ros.robot_mode_msg(-1)))[1] == "NO_CONTROLLER"
    assert ros_messages.read_safety_mode(_through_wire(ros.safety_mode_msg(3)))[1] == (
        "PROTECTIVE_STOP"
    )
    assert ros_messages.read_speed_scaling(_through_wire(ros.speed_scaling_msg(0.5))) == 0.5
    assert _through_wire(ros.speed_scaling_msg(0.5)).data == 50.0
    resp = codec.decode(codec.encode(ros.trigger_response(True, "ok")), t.TRIGGER_RESPONSE)
    assert ros_messages.read_trigger_response(resp) == (True, "ok")


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=3, max_size=3))
def test_quaternions_round_trip(rpy: list[float]) -> None:
    R = pin.rpy.rpyToMatrix(*rpy)
    x, y, z, w = quaternion_from_matrix(R)
    assert w >= 0.0 and math.isclose(x * x + y * y + z * z + w * w, 1.0)
    np.testing.assert_allclose(matrix_from_quaternion(x, y, z, w), R, atol=1e-12)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (1.0, -2.0, 0.5)
    np.testing.assert_allclose(pose_matrix(pose(T)), T, atol=1e-12)


@pytest.mark.parametrize("s", [0.0, 1.5, -1.25, 1.9999999999, 2**31 - 2.0, 1e-9])
def test_stamps(s: float) -> None:
    time = to_time(s)
    assert 0 <= time.nanosec < 1_000_000_000
    assert seconds(time) == pytest.approx(s, abs=1e-9)


@pytest.mark.parametrize("s", [math.nan, math.inf, 2.0**31])
def test_bad_stamps_raise(s: float) -> None:
    with pytest.raises(CodecError, match="stamp"):
        to_time(s)

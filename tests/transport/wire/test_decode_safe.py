"""decode_safe refuses bad payloads with a reason and never raises."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.transport.wire.test_roundtrip import ALL_TYPES
from transport.service import operator_requests
from transport.wire import codec, operator_messages, ros_messages
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import header, planar_twist, pose, twist6, vector3, wrench
from transport.wire.validate import check, max_size


def _operator(**changes: float) -> object:
    msg = operator_messages.operator_command_to_msg(
        (0.05, -0.02), (0.2, 0.1, 0.3), stamp=100.0, seq=7, console_id="console-1"
    )
    for path, value in changes.items():
        obj = msg
        *parents, leaf = path.split("__")
        for p in parents:
            obj = getattr(obj, p)
        setattr(obj, leaf, value)
    return msg


def _state_bytes() -> bytes:
    msg = t.msg_class(t.CONTROLLER_STATE)(
        header=header(5.0, "odom"),
        tick=10,
        mode="teleop",
        fault="none",
        press_force=25.0,
        force_setpoint=25.0,
        wrench_contact=wrench(np.zeros(6)),
        tool_twist=twist6(np.zeros(6)),
        base_command=planar_twist((0.0, 0.0, 0.0)),
        operator_base_command=planar_twist((0.0, 0.0, 0.0)),
        operator_sent_stamp=0.0,
        operator_applied_stamp=0.0,
        joint_positions=np.zeros(9),
        joint_velocity_command=np.zeros(9),
        contact_pose=pose(np.eye(4)),
        damping_lambda=0.0,
        sigma_min=math.nan,
        manipulability=math.nan,
        base_normal_scale=1.0,
        tilt_estimate=0.0,
        trajectory_progress=0.0,
        flags=["stale_input"],
        reach_margin=math.nan,
        joint_limit_margin=math.nan,
        dexterity_direction=vector3((0.0, 0.0)),
        dexterity_magnitude=0.0,
    )
    return codec.encode(msg)


def test_a_valid_operator_command_passes() -> None:
    msg, reason = codec.decode_safe(codec.encode(_operator()), t.OPERATOR_COMMAND)
    assert reason == ""
    assert msg.seq == 7


def test_state_may_carry_nan_while_stopped() -> None:
    msg, reason = codec.decode_safe(_state_bytes(), t.CONTROLLER_STATE)
    assert reason == ""
    assert math.isnan(msg.sigma_min)


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=40, deadline=None)
@given(data=st.binary(max_size=700), with_header=st.booleans())
def test_random_bytes_never_raise(type_name: str, data: bytes, with_header: bool) -> None:
    payload = (b"\x00\x01\x00\x00" + data) if with_header else data
    msg, reason = codec.decode_safe(payload, type_name)
    if msg is None:
        assert reason
    else:  # random bytes that happen to be a valid message must pass the checks
        assert reason == ""
        assert check(msg, type_name) == ""


def test_random_bytes_are_refused_with_a_reason() -> None:
    rng = random.Random(1)
    for _ in range(200):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 120)))
        msg, reason = codec.decode_safe(junk, t.OPERATOR_COMMAND)
        if junk[:4] not in (b"\x00\x01\x00\x00", b"\x00\x00\x00\x00"):
            assert msg is None
            assert "encapsulation header" in reason


@pytest.mark.parametrize("raw", [codec.encode(_operator()), _state_bytes()])
def test_every_truncation_is_refused(raw: bytes) -> None:
    type_name = t.OPERATOR_COMMAND if len(raw) < 200 else t.CONTROLLER_STATE
    for n in range(len(raw)):
        msg, reason = codec.decode_safe(raw[:n], type_name)
        assert msg is None, n
        assert reason


def test_trailing_bytes_are_refused() -> None:
    msg, reason = codec.decode_safe(codec.encode(_operator()) + bytes(16), t.OPERATOR_COMMAND)
    assert msg is None
    assert "do not decode" in reason


def test_oversized_payloads_are_refused() -> None:
    limit = max_size(t.OPERATOR_COMMAND)
    msg, reason = codec.decode_safe(b"\x00\x01\x00\x00" + bytes(limit), t.OPERATOR_COMMAND)
    assert msg is None
    assert f"at most {limit} bytes" in reason
    big = operator_messages.operator_command_to_msg(
        (0, 0), (0, 0, 0), stamp=1.0, seq=1, console_id="x" * 600
    )
    msg, reason = codec.decode_safe(codec.encode(big), t.OPERATOR_COMMAND)
    assert msg is None
    assert "at most" in reason


def test_wrong_type_is_refused() -> None:
    raw = codec.encode(_operator())
    msg, reason = codec.decode_safe(raw, t.OPERATOR_COMMAND, codec.encoding_of(t.MODE_REQUEST))
    assert msg is None
    assert "wrong type" in reason
    for other_raw in (
        _state_bytes(),
        codec.encode(ros_messages.twist_stamped_msg((0, 0, 0), stamp=1)),
    ):
        msg, reason = codec.decode_safe(other_raw, t.OPERATOR_COMMAND)
        assert msg is None
        assert reason
    msg, reason = codec.decode_safe(raw, t.OPERATOR_COMMAND, "text/plain")
    assert msg is None
    assert "application/cdr" in reason
    msg, reason = codec.decode_safe(raw, "omnisurf_msgs/msg/NoSuchThing")
    assert msg is None
    assert "unknown message type" in reason


@pytest.mark.parametrize(
    "field",
    [
        "tool_velocity__x",
        "tool_velocity__y",
        "base_velocity__linear__x",
        "base_velocity__linear__y",
        "base_velocity__angular__z",
    ],
)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_operator_commands_are_refused(field: str, value: float) -> None:
    msg, reason = codec.decode_safe(codec.encode(_operator(**{field: value})), t.OPERATOR_COMMAND)
    assert msg is None
    assert field.replace("__", ".") in reason
    assert "finite" in reason


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("tool_velocity__x", 11.0, "|tool_velocity|"),
        ("base_velocity__linear__y", -10.5, "|base_velocity.linear|"),
        ("base_velocity__angular__z", 20.0, "base_velocity.angular.z"),
        ("tool_velocity__z", 0.01, "tool_velocity.z"),
        ("base_velocity__angular__x", 0.1, "base_velocity.angular.x"),
        ("console_id", "x" * 65, "console_id"),
    ],
)
def test_absurd_operator_commands_are_refused(field: str, value: object, words: str) -> None:
    msg, reason = codec.decode_safe(codec.encode(_operator(**{field: value})), t.OPERATOR_COMMAND)
    assert msg is None
    assert words in reason
    assert "allowed" in reason


def test_bad_stamps_are_refused() -> None:
    raw = codec.encode(_operator(header__stamp__nanosec=1_000_000_000))
    msg, reason = codec.decode_safe(raw, t.OPERATOR_COMMAND)
    assert msg is None
    assert "nanosec" in reason


def test_bad_command_contents_are_refused() -> None:
    mode = operator_messages.mode_request_to_msg("stop", stamp=1.0, seq=1)
    mode.request = "jump"
    assert "request = 'jump'" in codec.decode_safe(codec.encode(mode), t.MODE_REQUEST)[1]

    from controller.raster import RasterParams

    traj = operator_requests.trajectory_request_to_msg(
        RasterParams(0.5, 0.05, 4, 0.05), stamp=1.0, seq=1
    )
    traj.kind = "zigzag"
    assert "kind" in codec.decode_safe(codec.encode(traj), t.TRAJECTORY_REQUEST)[1]
    traj.kind, traj.speed = "raster", math.nan
    assert "speed" in codec.decode_safe(codec.encode(traj), t.TRAJECTORY_REQUEST)[1]

    change = operator_messages.parameter_change_to_msg(
        {"admittance.damping": 90.0}, stamp=1.0, seq=1
    )
    for keys, values, words in (
        (["a"], [], "one value per key"),
        (["Bad Key"], ["1"], "parameter key"),
        (["a"], ["1 2"], "does not parse"),
        (["a"], ["1\nb = 2"], "exactly one value"),
    ):
        change.keys, change.values_toml = keys, values
        msg, reason = codec.decode_safe(codec.encode(change), t.PARAMETER_CHANGE)
        assert msg is None
        assert words in reason


def test_feedback_with_nan_is_refused() -> None:
    js = ros_messages.joint_state_msg(["a", "b"], [0.0, math.nan], [0.0, 0.0], stamp=1.0)
    assert "position" in codec.decode_safe(codec.encode(js), t.JOINT_STATE)[1]
    js = ros_messages.joint_state_msg(["a", "b"], [0.0, 0.0], [0.0], stamp=1.0)
    assert "velocity" in codec.decode_safe(codec.encode(js), t.JOINT_STATE)[1]
    w = ros_messages.wrench_stamped_msg((0, 0, math.inf, 0, 0, 0), stamp=1.0)
    assert "wrench.force.z" in codec.decode_safe(codec.encode(w), t.WRENCH_STAMPED)[1]


@pytest.mark.parametrize("payload", [None, 5, "text", [1, 2], object()])
def test_non_bytes_payloads_are_refused(payload: object) -> None:
    msg, reason = codec.decode_safe(payload, t.OPERATOR_COMMAND)
    assert msg is None
    assert reason


def test_decode_raises_only_codec_errors() -> None:
    with pytest.raises(CodecError):
        codec.decode(b"\x00\x01\x00\x00\xff", t.CONTROLLER_STATE)
    with pytest.raises(CodecError, match="cannot encode"):
        codec.encode(object())
    bad = _operator()
    bad.seq = -1  # uint64
    with pytest.raises(CodecError, match="OperatorCommand"):
        codec.encode(bad)

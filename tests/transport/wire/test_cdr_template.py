"""``CdrTemplate`` gives exactly ``codec.encode``'s bytes for the per-tick recording topics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.description import ARM_JOINTS
from transport.service.recording import tick_templates
from transport.wire import codec, operator_messages, ros_messages
from transport.wire.cdr_template import CdrTemplate
from transport.wire.errors import CodecError


def test_pertick_templates_match_the_codec_byte_for_byte() -> None:
    joints, wrench, odom, arm, base = tick_templates()
    rng = np.random.default_rng(7)
    for stamp in (0.0, 0.002, 12.345678901, 98765.4321, 2.0**31 - 2.0):
        q, qd, w = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6) * 30
        pose, vel, vb = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        assert joints.encode(stamp, (*q, *qd)) == codec.encode(
            ros_messages.joint_state_msg(ARM_JOINTS, q, qd, stamp=stamp)
        )
        assert wrench.encode(stamp, w) == codec.encode(
            ros_messages.wrench_stamped_msg(w, stamp=stamp)
        )
        x, y, yaw = pose
        v = (x, y, math.sin(yaw / 2.0), math.cos(yaw / 2.0), *vel)
        assert odom.encode(stamp, v) == codec.encode(
            ros_messages.odometry_msg(pose, vel, stamp=stamp)
        )
        assert arm.encode(stamp, qd) == codec.encode(ros_messages.float64_multi_array_msg(qd))
        assert base.encode(stamp, vb) == codec.encode(
            ros_messages.twist_stamped_msg(vb, stamp=stamp)
        )


def test_zeros_and_negative_zero_round_trip() -> None:
    _, wrench, *_ = tick_templates()
    w = np.array([0.0, -0.0, 1e-300, -1e300, 0.0, 5.0])
    data = wrench.encode(1.5, w)
    assert data == codec.encode(ros_messages.wrench_stamped_msg(w, stamp=1.5))
    msg, reason = codec.decode_safe(data, "geometry_msgs/msg/WrenchStamped")
    assert msg is not None, reason
    np.testing.assert_array_equal(ros_messages.read_wrench_stamped(msg), w)


def test_a_message_deriving_its_fields_from_the_values_is_refused() -> None:
    # the yaw becomes a quaternion: the probe value is not in the bytes
    with pytest.raises(CodecError, match="found 0 times, allowed once"):
        CdrTemplate(lambda s, v: ros_messages.odometry_msg(v[:3], v[3:], stamp=s), 6)


def test_encode_many_gives_each_rows_single_encoding() -> None:
    joints, wrench, *_ = tick_templates()
    rng = np.random.default_rng(3)
    stamps = np.concatenate(([0.0, 0.002, 1.0 - 1e-10], rng.uniform(0, 1e5, size=20)))
    values = rng.normal(size=(stamps.size, 12))
    many = joints.encode_many(stamps, values)
    assert many == [joints.encode(s, v) for s, v in zip(stamps, values, strict=True)]
    with pytest.raises(CodecError, match="finite time"):
        wrench.encode_many(np.array([1.0, np.nan]), np.zeros((2, 6)))


def test_integer_fields_are_written_in_their_format() -> None:
    template = CdrTemplate(
        lambda s, v, k: operator_messages.operator_command_to_msg(
            v[:2], v[2:5], stamp=s, seq=int(k[0])
        ),
        5,
        ints=("<Q",),
    )
    v = np.array([0.01, -0.02, 0.1, 0.0, -0.3])
    for seq in (0, 1, 2**40 + 3):
        expected = codec.encode(
            operator_messages.operator_command_to_msg(v[:2], v[2:], stamp=2.5, seq=seq)
        )
        assert template.encode(2.5, v, (seq,)) == expected
        assert template.encode_many(np.array([2.5]), v[None], np.array([[seq]])) == [expected]
    with pytest.raises(ValueError, match="allowed"):
        CdrTemplate(lambda s, v, k: None, 1, ints=("<h",))

"""``CdrTemplate`` gives exactly ``codec.encode``'s bytes for the per-tick recording topics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.description import ARM_JOINTS
from transport import codec
from transport.cdr_template import CdrTemplate
from transport.errors import CodecError
from transport.service_recording import _tick_templates


def test_per_tick_templates_match_the_codec_byte_for_byte() -> None:
    joints, wrench, odom, arm, base = _tick_templates()
    rng = np.random.default_rng(7)
    for stamp in (0.0, 0.002, 12.345678901, 98765.4321, 2.0**31 - 2.0):
        q, qd, w = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6) * 30
        pose, vel, vb = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        assert joints.encode(stamp, (*q, *qd)) == codec.encode(
            codec.joint_state_msg(ARM_JOINTS, q, qd, stamp=stamp)
        )
        assert wrench.encode(stamp, w) == codec.encode(codec.wrench_stamped_msg(w, stamp=stamp))
        x, y, yaw = pose
        v = (x, y, math.sin(yaw / 2.0), math.cos(yaw / 2.0), *vel)
        assert odom.encode(stamp, v) == codec.encode(codec.odometry_msg(pose, vel, stamp=stamp))
        assert arm.encode(stamp, qd) == codec.encode(codec.float64_multi_array_msg(qd))
        assert base.encode(stamp, vb) == codec.encode(codec.twist_stamped_msg(vb, stamp=stamp))


def test_zeros_and_negative_zero_round_trip() -> None:
    _, wrench, *_ = _tick_templates()
    w = np.array([0.0, -0.0, 1e-300, -1e300, 0.0, 5.0])
    data = wrench.encode(1.5, w)
    assert data == codec.encode(codec.wrench_stamped_msg(w, stamp=1.5))
    msg, reason = codec.decode_safe(data, "geometry_msgs/msg/WrenchStamped")
    assert msg is not None, reason
    np.testing.assert_array_equal(codec.read_wrench_stamped(msg), w)


def test_a_message_deriving_its_fields_from_the_values_is_refused() -> None:
    # the yaw becomes a quaternion: the probe value is not in the bytes
    with pytest.raises(CodecError, match="found 0 times, allowed once"):
        CdrTemplate(lambda s, v: codec.odometry_msg(v[:3], v[3:], stamp=s), 6)

"""The relay's command readers: clamping, and every refusal with its reason (never raised)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from transport.relay import Accepted, Refused, RelayConfig, RelayError, read_arm, read_base
from transport.relay.commands import arm_payload, base_payload
from transport.wire import codec, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_twist, twist
from transport.wire.robot_profile import load_profile

LIMITS = (3.14, 3.14, 3.14, 2.0, 2.0, 2.0)
ARM_ENC = codec.encoding_of(t.FLOAT64_MULTI_ARRAY)


def _arm(values: list[float]) -> bytes:
    return codec.encode(ros_messages.float64_multi_array_msg(values))


def _base(payload: object, encoding: object = None, base_type: str = t.TWIST) -> Accepted | Refused:
    return read_base(payload, encoding, base_type, 1.0, 1.5)


def test_an_arm_command_within_its_limits_passes_unchanged() -> None:
    res = read_arm(_arm([0.1, -0.2, 0.3, 0.0, 1.9, -1.9]), ARM_ENC, LIMITS)
    assert isinstance(res, Accepted) and res.clamped == ""
    assert res.values.tolist() == [0.1, -0.2, 0.3, 0.0, 1.9, -1.9]


def test_each_joint_speed_is_clipped_to_its_limit() -> None:
    res = read_arm(_arm([5.0, -5.0, 0.1, 2.5, -2.5, 0.0]), None, LIMITS)
    assert isinstance(res, Accepted)
    assert res.values.tolist() == [3.14, -3.14, 0.1, 2.0, -2.0, 0.0]
    assert "joint 0" in res.clamped and "joint 4" in res.clamped and "joint 2" not in res.clamped


@pytest.mark.parametrize(
    ("payload", "encoding", "reason"),
    [
        (_arm([0.0] * 5), ARM_ENC, "5 values: allowed 6"),
        (_arm([math.nan] + [0.0] * 5), ARM_ENC, "NaN or infinite"),
        (_arm([math.inf] + [0.0] * 5), None, "NaN or infinite"),
        (b"", None, "allowed the CDR"),
        (b"\x00\x01\x00\x00garbage", None, "do not decode"),
        (_arm([0.0] * 6) + b"\x00" * 8, None, "size mismatch"),
        (b"\x00\x01\x00\x00" + b"\x00" * (2 << 20), None, "allowed at most"),
        (
            codec.encode(ros_messages.speed_scaling_msg(1.0)),
            codec.encoding_of(t.FLOAT64),
            "wrong type",
        ),
        (_arm([0.0] * 6), "text/plain", "allowed 'application/cdr"),
        (1.5, None, "allowed bytes"),
    ],
)
def test_a_bad_arm_command_is_refused_with_a_reason(
    payload: object, encoding: object, reason: str
) -> None:
    res = read_arm(payload, encoding, LIMITS)
    assert isinstance(res, Refused) and reason in res.reason, res


def test_random_bytes_never_raise() -> None:
    rng = random.Random(7)
    good = _arm([0.1] * 6)
    for _ in range(2000):
        data = bytearray(good)
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        data = data[: rng.randint(0, len(data) + 8)]
        for res in (read_arm(bytes(data), None, LIMITS), _base(bytes(data))):
            assert isinstance(res, Accepted | Refused)
            if isinstance(res, Accepted):
                assert np.isfinite(res.values).all()


def test_the_base_twist_is_clamped_keeping_its_direction() -> None:
    res = _base(codec.encode(planar_twist((3.0, 4.0, -2.0))), codec.encoding_of(t.TWIST))
    assert isinstance(res, Accepted) and res.clamped
    assert res.values == pytest.approx((0.6, 0.8, -1.5))
    ok = _base(codec.encode(planar_twist((0.3, -0.2, 0.5))))
    assert isinstance(ok, Accepted) and ok.clamped == "" and ok.values.tolist() == [0.3, -0.2, 0.5]


def test_a_base_command_of_either_twist_type_is_read_by_its_encoding() -> None:
    stamped = codec.encode(ros_messages.twist_stamped_msg((0.5, 0.0, 0.1), stamp=1.0))
    res = _base(stamped, codec.encoding_of(t.TWIST_STAMPED), base_type=t.TWIST)
    assert isinstance(res, Accepted) and res.values.tolist() == [0.5, 0.0, 0.1]
    plain = codec.encode(planar_twist((0.5, 0.0, 0.1)))
    res = _base(plain, codec.encoding_of(t.TWIST), base_type=t.TWIST_STAMPED)
    assert isinstance(res, Accepted)
    # Without an encoding the payload is the profile's type: a TwistStamped is not a Twist.
    assert isinstance(_base(stamped, None, base_type=t.TWIST), Refused)


@pytest.mark.parametrize(
    ("payload", "encoding", "reason"),
    [
        (codec.encode(planar_twist((math.nan, 0.0, 0.0))), None, "NaN or infinite"),
        (codec.encode(planar_twist((0.0, 0.0, -math.inf))), None, "NaN or infinite"),
        (codec.encode(twist((0.1, 0.0, 0.2), (0.0, 0.0, 0.0))), None, "allowed 0"),
        (codec.encode(twist((0.0, 0.0, 0.0), (0.3, 0.0, 0.0))), None, "allowed 0"),
        (_arm([0.0] * 6), ARM_ENC, "wrong type"),
        (b"\x00\x01\x00\x00", None, "do not decode"),
        (codec.encode(planar_twist((0.0, 0.0, 0.0))), "application/cdr;no/msg/Such", "unknown"),
    ],
)
def test_a_bad_base_command_is_refused_with_a_reason(
    payload: object, encoding: object, reason: str
) -> None:
    res = _base(payload, encoding)
    assert isinstance(res, Refused) and reason in res.reason, res


def test_the_payloads_put_on_the_bridge_decode_as_the_profiles_types() -> None:
    arm = codec.decode(arm_payload([0.5] * 6), t.FLOAT64_MULTI_ARRAY)
    assert list(arm.data) == [0.5] * 6 and list(arm.layout.dim) == []
    plain = codec.decode(base_payload([0.1, 0.2, 0.3], t.TWIST), t.TWIST)
    assert (plain.linear.x, plain.linear.y, plain.angular.z) == (0.1, 0.2, 0.3)
    stamped = codec.decode(base_payload([0.1, 0.2, 0.3], t.TWIST_STAMPED), t.TWIST_STAMPED)
    assert stamped.header.frame_id == "base_link" and stamped.twist.angular.z == 0.3


@pytest.mark.parametrize("timeout", [0.0099, 0.2001, math.nan, -1.0])
def test_a_timeout_outside_its_range_is_refused(timeout: float) -> None:
    with pytest.raises(RelayError, match=r"timeout .* is not allowed: \[0\.010, 0\.200\] s"):
        RelayConfig(profile=load_profile(), timeout=timeout)


def test_the_timeout_defaults_to_the_profiles() -> None:
    profile = load_profile()
    assert RelayConfig(profile=profile).watch_timeout == profile.relay_timeout
    assert RelayConfig(profile=profile, timeout=0.01).watch_timeout == 0.01

"""Every message round-trips through encode / decode, whatever its field values."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.transport.wire.strategies import message, same
from transport.wire import msgtypes as t
from transport.wire.codec import CDR_LE_HEADER, decode, encode, encoding_of, type_of_encoding

STANDARD = (
    t.TWIST,
    t.TWIST_STAMPED,
    t.WRENCH_STAMPED,
    t.JOINT_STATE,
    t.ODOMETRY,
    t.FLOAT64,
    t.FLOAT64_MULTI_ARRAY,
    t.ROBOT_MODE,
    t.SAFETY_MODE,
    t.TRIGGER_REQUEST,
    t.TRIGGER_RESPONSE,
)
ALL_TYPES = t.own_type_names() + STANDARD


def test_every_msg_file_is_registered() -> None:
    names = set(t.own_type_names())
    assert len(names) == 16
    for required in (
        "OperatorCommand",
        "ModeRequest",
        "TrajectoryRequest",
        "ParameterChange",
        "ParameterReply",
        "ControllerState",
        "ControllerStatus",
        "ControllerEvent",
        "SimTruth",
        "ReplayControl",
        "ReplayReply",
        "ReplayStatus",
    ):
        assert f"omnisurf_msgs/msg/{required}" in names


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_round_trip(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message(type_name))
    raw = encode(msg)
    assert raw[:4] == CDR_LE_HEADER
    back = decode(raw, type_name)
    assert same(msg, back)
    assert encode(back) == raw


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_encoding_string_names_the_type(type_name: str) -> None:
    encoding = encoding_of(type_name)
    assert encoding == f"application/cdr;{type_name}"
    assert type_of_encoding(encoding) == type_name

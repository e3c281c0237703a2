"""The CDR bytes are those of ROS 2 / DDS: checked against rosbags' own Jazzy store and by hand."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from transport.wire import codec, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_twist, twist

JAZZY = get_typestore(Stores.ROS2_JAZZY)  # an independent store, untouched by the project


def _jazzy_bytes(msg: object, type_name: str) -> bytes:
    return bytes(JAZZY.serialize_cdr(msg, type_name, little_endian=True))


def test_twist_is_52_bytes_and_laid_out_as_cdr() -> None:
    msg = twist((1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    raw = codec.encode(msg)
    assert len(raw) == 52
    assert raw == b"\x00\x01\x00\x00" + struct.pack("<6d", 1, 2, 3, 4, 5, 6)
    V = JAZZY.types[t.VECTOR3]
    reference = JAZZY.types[t.TWIST](linear=V(x=1.0, y=2.0, z=3.0), angular=V(x=4.0, y=5.0, z=6.0))
    assert raw == _jazzy_bytes(reference, t.TWIST)


def test_wrench_stamped_is_76_bytes_with_a_short_frame_id() -> None:
    w = np.array((1.0, -2.0, 3.5, 0.1, 0.2, -0.3))
    raw = codec.encode(ros_messages.wrench_stamped_msg(w, stamp=12.5, frame_id="tool0"))
    assert len(raw) == 76
    # header 4 | sec, nanosec 8 | frame_id: length + "tool0\0" 10 | pad to 24 | six float64
    expected = (
        b"\x00\x01\x00\x00"
        + struct.pack("<iI", 12, 500_000_000)
        + struct.pack("<I", 6)
        + b"tool0\x00"
        + bytes(6)
        + struct.pack("<6d", *w)
    )
    assert raw == expected
    J = JAZZY.types
    V = J[t.VECTOR3]
    ref = J[t.WRENCH_STAMPED](
        header=J[t.HEADER](stamp=J[t.TIME](sec=12, nanosec=500_000_000), frame_id="tool0"),
        wrench=J[t.WRENCH](force=V(x=1.0, y=-2.0, z=3.5), torque=V(x=0.1, y=0.2, z=-0.3)),
    )
    assert raw == _jazzy_bytes(ref, t.WRENCH_STAMPED)
    # The UR driver's own frame name is longer: 84 B.
    assert len(codec.encode(ros_messages.wrench_stamped_msg(w, stamp=0.0))) == 84


@pytest.mark.parametrize(
    ("msg", "type_name"),
    [
        (ros_messages.twist_stamped_msg((0.3, -0.1, 0.2), stamp=1.25), t.TWIST_STAMPED),
        (
            ros_messages.joint_state_msg(["a", "b"], [0.1, 0.2], [1.0, 2.0], stamp=3.0),
            t.JOINT_STATE,
        ),
        (ros_messages.odometry_msg((1.0, 2.0, 0.5), (0.1, 0.0, 0.3), stamp=7.0), t.ODOMETRY),
        (ros_messages.float64_multi_array_msg(np.arange(6.0)), t.FLOAT64_MULTI_ARRAY),
    ],
)
def test_standard_types_match_rosbags_directly(msg: object, type_name: str) -> None:
    raw = codec.encode(msg)
    assert raw[:4] == b"\x00\x01\x00\x00"
    reference = JAZZY.deserialize_cdr(raw, type_name)  # the reference store reads it ...
    assert _jazzy_bytes(reference, type_name) == raw  # ... and writes the same bytes


def test_float64_multi_array_of_six_speeds_size() -> None:
    # header 4 | dim count 4 | data_offset 4 | data count 4 | pad 4 | 6 float64
    assert len(codec.encode(ros_messages.float64_multi_array_msg(np.zeros(6)))) == 4 + 16 + 48


def test_trigger_request_is_one_byte() -> None:
    assert codec.encode(ros_messages.trigger_request()) == b"\x00\x01\x00\x00\x00"


@pytest.mark.parametrize("type_name", t.own_type_names())
def test_schema_text_is_ros2_msgdef(type_name: str) -> None:
    text = codec.schema_text(type_name)
    own, *dependencies = text.split("=" * 80 + "\n")
    assert "MSG: " not in own
    if "std_msgs/Header header" in own:
        # ROS 2 spelling (a ROS 1 msgdef would say "Header header" and "time stamp").
        assert "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp" in text
        assert "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec" in text
    assert all(d.startswith("MSG: ") for d in dependencies)
    assert codec.type_hash(type_name).startswith("RIHS01_")


def test_operator_command_schema_lists_its_fields() -> None:
    text = codec.schema_text(t.OPERATOR_COMMAND)
    for line in (
        "std_msgs/Header header",
        "uint64 seq",
        "geometry_msgs/Vector3 tool_velocity",
        "geometry_msgs/Twist base_velocity",
        "bool enable",
        "string console_id",
    ):
        assert line in text


def test_planar_twist_places_yaw_rate_on_angular_z() -> None:
    msg = planar_twist((0.1, 0.2, 0.3))
    assert (msg.linear.x, msg.linear.y, msg.linear.z) == (0.1, 0.2, 0.0)
    assert (msg.angular.x, msg.angular.y, msg.angular.z) == (0.0, 0.0, 0.3)

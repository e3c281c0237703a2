"""Robot profiles: the shipped one reads back with the upstream defaults, and a bad value is
refused naming its key and what is allowed."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from transport.wire import msgtypes as t
from transport.wire.robot_profile import DEFAULT_PROFILE, ProfileError, load_profile, parse_profile


def _table() -> dict:
    return tomllib.loads(DEFAULT_PROFILE.read_text())


def test_the_shipped_profile_is_the_rbkairos_ros2_configuration() -> None:
    p = load_profile()
    assert p.base.command_topic == "/robot/robotnik_base_control/cmd_vel_unstamped"
    assert p.base.command_type == t.TWIST and p.base.timeout == 2.0
    assert (p.base.linear_limit, p.base.angular_limit) == (1.0, 1.5)
    assert p.relay_timeout == 0.05
    assert p.key(p.arm.command_topic) == "forward_velocity_controller/commands"
    assert p.commanded_types()[p.base.command_topic] == "geometry_msgs/msg/Twist"
    assert p.published_types()[p.arm.program_running_topic] == "std_msgs/msg/Bool"
    assert p.ros_topics().key("base_command") == "robot/robotnik_base_control/cmd_vel_unstamped"


def test_a_namespace_prefixes_every_key() -> None:
    table = _table()
    table["bridge"]["namespace"] = "/kairos"
    p = parse_profile(table)
    assert p.key(p.arm.joint_states_topic) == "kairos/joint_states"
    assert p.ros_topics().key("odometry") == "kairos/robot/robotnik_base_control/odom"


@pytest.mark.parametrize(
    ("section", "key", "value", "named"),
    [
        ("relay", "timeout", 0.5, "relay.timeout = 0.5 is not allowed: a number in [0.01, 0.2]"),
        ("relay", "timeout", 0.005, "relay.timeout"),
        ("base", "stamped", "yes", "base.stamped = 'yes' is not allowed: true or false"),
        ("base", "linear_limit", float("nan"), "base.linear_limit"),
        ("arm", "wrench_sign", "inward", "arm.wrench_sign = 'inward' is not allowed: one of"),
        ("arm", "joint_speed_limits", [1.0] * 5, "arm.joint_speed_limits"),
        ("arm", "joint_speed_limits", [1.0] * 5 + [99.0], "arm.joint_speed_limits"),
        ("arm", "command_topic", "/bad topic", "arm.command_topic = '/bad topic'"),
        ("arm", "speed_scaling_unit", "permille", "arm.speed_scaling_unit"),
    ],
)
def test_a_bad_value_is_refused_naming_its_key(
    section: str, key: str, value: object, named: str
) -> None:
    table = _table()
    table[section][key] = value
    with pytest.raises(ProfileError, match=None) as exc:
        parse_profile(table, source="p.toml")
    assert named in str(exc.value) and str(exc.value).startswith("p.toml: ")


def test_missing_and_unknown_keys_are_named(tmp_path: Path) -> None:
    table = _table()
    del table["base"]["timeout"]
    with pytest.raises(ProfileError, match="base.timeout is missing"):
        parse_profile(table)
    table = _table()
    table["base"]["cmd_vel"] = "/x"
    with pytest.raises(ProfileError, match="base.cmd_vel is not a profile key; allowed"):
        parse_profile(table)
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\n")
    with pytest.raises(ProfileError, match="not TOML"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="cannot read robot profile"):
        load_profile(tmp_path / "absent.toml")
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ProfileError):
        load_profile(deep)

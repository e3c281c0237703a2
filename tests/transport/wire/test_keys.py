"""Key expressions are valid for Zenoh, the bridge mapping is right, QoS is as documented."""

from __future__ import annotations

import pytest
import zenoh

from transport.wire import keys, qos
from transport.wire.errors import KeyExprError
from transport.wire.keys import ROS_TYPES, RosTopics, ros_topic_key

PROJECT_KEYS = ("operator", "mode", "trajectory", "params", "lease", "state", "status", "events")
PROJECT_KEYS += ("description", "alive", "commands", "consoles_alive")


@pytest.mark.parametrize("robot", ["rb1", "RB-Kairos_2", "lab.robot-3", "7"])
def test_project_keys_are_valid_key_expressions(robot: str) -> None:
    for name in PROJECT_KEYS:
        key = getattr(keys, name)(robot)
        assert str(zenoh.KeyExpr(key)) == key
        assert key.startswith(f"omnisurf/{robot}/")
    assert str(zenoh.KeyExpr(keys.console_alive(robot, "console-1"))) == (
        f"omnisurf/{robot}/console/console-1/alive"
    )
    assert zenoh.KeyExpr(keys.all_status()).intersects(zenoh.KeyExpr(keys.status(robot)))
    assert zenoh.KeyExpr(keys.commands(robot)).includes(zenoh.KeyExpr(keys.mode(robot)))


def test_project_key_layout() -> None:
    assert keys.operator("rb1") == "omnisurf/rb1/cmd/operator"
    assert keys.mode("rb1") == "omnisurf/rb1/cmd/mode"
    assert keys.trajectory("rb1") == "omnisurf/rb1/cmd/trajectory"
    assert keys.params("rb1") == "omnisurf/rb1/cmd/params"
    assert keys.lease("rb1") == "omnisurf/rb1/cmd/lease"
    assert keys.state("rb1") == "omnisurf/rb1/state"
    assert keys.status("rb1") == "omnisurf/rb1/status"
    assert keys.events("rb1") == "omnisurf/rb1/events"
    assert keys.description("rb1") == "omnisurf/rb1/description"
    assert keys.alive("rb1") == "omnisurf/rb1/alive"


@pytest.mark.parametrize("robot", ["", "a/b", "*", "**", "a b", "$x", "r?", "r#1", "-r", "x" * 65])
def test_bad_robot_names_are_refused(robot: str) -> None:
    with pytest.raises(KeyExprError, match="allowed"):
        keys.state(robot)


def test_bridge_keys_without_namespace() -> None:
    assert RosTopics().keys() == {
        "arm_command": "forward_velocity_controller/commands",
        "joint_states": "joint_states",
        "wrench": "force_torque_sensor_broadcaster/wrench",
        "base_command": "robot/robotnik_base_control/cmd_vel",
        "odometry": "robot/robotnik_base_control/odom",
        "robot_mode": "io_and_status_controller/robot_mode",
        "safety_mode": "io_and_status_controller/safety_mode",
        "program_running": "io_and_status_controller/robot_program_running",
        "speed_scaling": "speed_scaling_state_broadcaster/speed_scaling",
        "zero_ftsensor": "io_and_status_controller/zero_ftsensor",
    }


@pytest.mark.parametrize("namespace", ["/bot1", "bot1", "/bot1/", "site/bot1"])
def test_bridge_keys_with_namespace(namespace: str) -> None:
    topics = RosTopics(namespace=namespace)
    ns = namespace.strip("/")
    for name, key in topics.keys().items():
        assert key == f"{ns}/{getattr(RosTopics(), name).lstrip('/')}"
        assert str(zenoh.KeyExpr(key)) == key
    assert topics.key("joint_states") == f"{ns}/joint_states"


def test_topic_mapping_and_overrides() -> None:
    assert ros_topic_key("/a/b") == "a/b"
    assert ros_topic_key("/a/b", "/ns") == "ns/a/b"
    assert ros_topic_key("a/b", "") == "a/b"
    topics = RosTopics.for_base("rbkairos", joint_states="/arm/joint_states")
    assert topics.key("base_command") == "rbkairos/robotnik_base_control/cmd_vel"
    assert topics.key("odometry") == "rbkairos/robotnik_base_control/odom"
    assert topics.key("joint_states") == "arm/joint_states"
    with pytest.raises(KeyExprError, match="no ROS topic"):
        topics.key("namespace")


@pytest.mark.parametrize("topic", ["/a//b", "/1abc", "/a b", "/a/*", "/", ""])
def test_bad_topics_are_refused(topic: str) -> None:
    with pytest.raises(KeyExprError):
        RosTopics(joint_states=topic)


def test_every_stream_has_a_type_and_qos() -> None:
    assert set(ROS_TYPES) == {f for f in RosTopics.__dataclass_fields__ if f != "namespace"}
    assert set(qos.BRIDGE) == set(ROS_TYPES)
    assert set(qos.PROJECT) == set(keys.TYPES)


def test_qos_as_zenoh_documents_it() -> None:
    P, C = zenoh.Priority, zenoh.CongestionControl
    op = qos.OPERATOR
    assert (op.priority, op.congestion_control, op.express) == (P.REAL_TIME, C.DROP, True)
    assert qos.MODE.congestion_control == C.BLOCK and qos.MODE.priority == P.REAL_TIME
    assert qos.PARAMS.congestion_control == C.BLOCK
    assert (qos.STATE.priority, qos.STATE.congestion_control) == (P.DATA_HIGH, C.DROP)
    assert qos.STATE.keep_newest
    assert isinstance(qos.STATE.handler(), zenoh.handlers.RingChannel)
    assert qos.EVENTS.congestion_control == C.BLOCK and not qos.EVENTS.keep_newest
    assert qos.MODE.publisher_options()["reliability"] == zenoh.Reliability.RELIABLE
    assert set(qos.OPERATOR.put_options()) == {"priority", "congestion_control", "express"}

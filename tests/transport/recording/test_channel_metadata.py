"""Every channel of a recording carries rosbag2's channel metadata: ``offered_qos_profiles``
(YAML, reliable + transient-local on latched topics, reliable + volatile keep-last elsewhere) and
``topic_type_hash`` (RIHS01); the ``mcap`` reader, its ROS 2 decoder and rosbags still read the
file, rosbags with the QoS as recorded."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mcap")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

from mcap.reader import make_reader  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.interfaces import QosDurability, QosHistory, QosReliability  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from transport.recording.channel_metadata import (  # noqa: E402
    QOS_KEY,
    TYPE_HASH_KEY,
    is_latched,
)
from transport.recording.writer import SessionRecorder  # noqa: E402
from transport.wire import controller_messages, ros_messages, topics  # noqa: E402
from transport.wire import msgtypes as t  # noqa: E402

LATCHED = {topics.ROBOT_MODE, topics.SAFETY_MODE, topics.PROGRAM_RUNNING, "/ns/custom_latched"}
POLICY_KEYS = [
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
]


def _record(path: Path) -> dict[str, str]:
    """Records one message per topic; topic -> type."""
    msgs: dict[str, tuple[str, Any]] = {
        topics.JOINT_STATES: (
            t.JOINT_STATE,
            ros_messages.joint_state_msg("a", [0.0], [0.0], stamp=1.0),
        ),
        topics.WRENCH: (t.WRENCH_STAMPED, ros_messages.wrench_stamped_msg(np.zeros(6), stamp=1.0)),
        topics.EVENTS: (t.CONTROLLER_EVENT, controller_messages.event_msg("e", stamp=1.0)),
        topics.ROBOT_MODE: (t.ROBOT_MODE, t.msg_class(t.ROBOT_MODE)(mode=7)),
        topics.SAFETY_MODE: (t.SAFETY_MODE, t.msg_class(t.SAFETY_MODE)(mode=1)),
        topics.PROGRAM_RUNNING: (t.BOOL, t.msg_class(t.BOOL)(data=True)),
        "/ns/custom_latched": (t.FLOAT64, t.msg_class(t.FLOAT64)(data=1.0)),
        "/plain_bool": (t.BOOL, t.msg_class(t.BOOL)(data=False)),
    }
    with SessionRecorder(path, {"robot": "unit"}, latched_topics={"/ns/custom_latched"}) as rec:
        for i, (topic, (type_name, msg)) in enumerate(msgs.items()):
            rec.record(topic, type_name, msg, 1000 + i)
    assert rec.written == len(msgs) and rec.failed == 0
    return {topic: type_name for topic, (type_name, _msg) in msgs.items()}


def _yaml_load(text: str) -> Any:
    """The YAML as data: PyYAML if installed, else ruamel.yaml (rosbags' own YAML library)."""
    try:
        import yaml  # type: ignore[import-untyped]

        return yaml.safe_load(text)
    except ImportError:
        from ruamel.yaml import YAML

        return YAML(typ="safe").load(text)


def _structure(text: str) -> list[str]:
    """The text form checked without a YAML library: one list item, the policies in rosbag2's
    order, each duration as sec/nsec."""
    lines = text.split("\n")
    assert lines[0].startswith("- history: ")
    top = [ln.lstrip("- ").split(":")[0] for ln in lines if re.match(r"(- |  )[a-z_]+:", ln)]
    subs = [ln.strip() for ln in lines if ln.startswith("    ")]
    assert subs == ["sec: 0", "nsec: 0"] * 3
    return top


def test_every_channel_carries_qos_and_type_hash(tmp_path: Path) -> None:
    path = tmp_path / "q.mcap"
    types = _record(path)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(types)
    for topic, channel in channels.items():
        assert set(channel.metadata) == {QOS_KEY, TYPE_HASH_KEY}, topic
        assert channel.metadata[TYPE_HASH_KEY] == t.type_hash(types[topic])
        assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", channel.metadata[TYPE_HASH_KEY])
        text = channel.metadata[QOS_KEY]
        assert _structure(text) == POLICY_KEYS, topic
        (qos,) = _yaml_load(text)
        assert list(qos) == POLICY_KEYS
        latched = topic in LATCHED
        assert (qos["history"], qos["reliability"], qos["liveliness"]) == (1, 1, 1), topic
        assert qos["durability"] == (1 if latched else 2), topic
        assert qos["depth"] == (1 if latched else 10), topic
        assert qos["deadline"] == {"sec": 0, "nsec": 0}
        assert qos["avoid_ros_namespace_conventions"] is False


def test_latched_is_decided_by_name_type_or_choice() -> None:
    assert is_latched("/robot_arm/io_and_status_controller/robot_program_running", t.BOOL)
    assert is_latched("/anything", t.SAFETY_MODE)
    assert not is_latched("/plain_bool", t.BOOL)
    assert not is_latched(topics.EVENTS, t.CONTROLLER_EVENT)
    assert is_latched("/x", t.FLOAT64, {"/x"})


def test_mcap_decoder_and_rosbags_still_read_it(tmp_path: Path) -> None:
    path = tmp_path / "q.mcap"
    types = _record(path)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        decoded = {c.topic: m for _s, c, _msg, m in reader.iter_decoded_messages()}
    assert decoded[topics.ROBOT_MODE].mode == 7
    assert decoded[topics.PROGRAM_RUNNING].data is True

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as bag:
        conns = {c.topic: c for c in bag.connections}
        assert set(conns) == set(types)
        for topic, conn in conns.items():
            (qos,) = conn.ext.offered_qos_profiles
            assert qos.history == QosHistory.KEEP_LAST
            assert qos.reliability == QosReliability.RELIABLE
            want = QosDurability.TRANSIENT_LOCAL if topic in LATCHED else QosDurability.VOLATILE
            assert qos.durability == want, topic
        mode = conns[topics.SAFETY_MODE]
        _, _, raw = next(bag.messages(connections=[mode]))
        assert bag.deserialize(raw, mode.msgtype).mode == 1

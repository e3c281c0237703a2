"""What each MCAP channel of a recording says besides its schema: the ``ros2`` profile's
channel metadata, as rosbag2's MCAP storage writes it.

- ``offered_qos_profiles``: a YAML list of the QoS profiles the topic's publishers offered
  (MCAP's registry requires it for the ``ros2`` profile; ``ros2 bag play`` offers them again).
  It is written in rosbag2's integer form (history 1 = keep_last, reliability 1 = reliable,
  durability 1 = transient_local / 2 = volatile, liveliness 1 = automatic; durations as ``sec``
  and ``nsec``, 0 = the RMW default): rosbag2 reads the channel metadata of an MCAP file
  without its own ``rosbag2`` metadata record as version 2, whose decoder takes integers (the
  string form of version 9 fails there), and rosbags reads both.
- ``topic_type_hash``: the type's ``RIHS01_<sha256>`` (``transport.wire.msgtypes.type_hash``).

QoS per topic:

- latched topics (the UR driver's ``robot_mode``, ``safety_mode``, ``robot_program_running``:
  published on change): reliable, transient-local, keep-last 1, as the driver offers them, so a
  subscriber that joins a playback late still gets the current mode;
- every other topic: reliable, volatile, keep-last 10 (ROS 2's default). Reliable is what the
  drivers' and omnisurf's publishers offer and a reliable offer matches reliable and
  best-effort subscribers alike; volatile because a late subscriber must never get an old joint
  state, command or fault as if it were new.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

from transport.wire import msgtypes as t
from transport.wire import topics

QOS_KEY = "offered_qos_profiles"
TYPE_HASH_KEY = "topic_type_hash"
LATCHED_TOPICS = frozenset({topics.ROBOT_MODE, topics.SAFETY_MODE, topics.PROGRAM_RUNNING})
LATCHED_TYPES = frozenset({t.ROBOT_MODE, t.SAFETY_MODE})
# The last name component of the UR driver's latched topics, whatever the namespace.
LATCHED_NAMES = frozenset(name.rsplit("/", 1)[-1] for name in LATCHED_TOPICS)

# rosbag2's integer policy values (rmw_qos_*_policy_t).
KEEP_LAST = 1
RELIABLE = 1
TRANSIENT_LOCAL = 1
VOLATILE = 2
AUTOMATIC = 1


@dataclass(frozen=True, slots=True)
class OfferedQos:
    """One offered QoS profile (the policies a recording keeps).

    Attributes:
        depth: keep-last depth.
        durability: ``TRANSIENT_LOCAL`` or ``VOLATILE``.
    """

    depth: int
    durability: int

    def yaml(self) -> str:
        """The profile as one item of rosbag2's YAML list."""
        zero = "\n    sec: 0\n    nsec: 0"
        return (
            f"- history: {KEEP_LAST}\n"
            f"  depth: {self.depth}\n"
            f"  reliability: {RELIABLE}\n"
            f"  durability: {self.durability}\n"
            f"  deadline:{zero}\n"
            f"  lifespan:{zero}\n"
            f"  liveliness: {AUTOMATIC}\n"
            f"  liveliness_lease_duration:{zero}\n"
            "  avoid_ros_namespace_conventions: false"
        )


LATCHED_QOS = OfferedQos(depth=1, durability=TRANSIENT_LOCAL)
STREAM_QOS = OfferedQos(depth=10, durability=VOLATILE)


def is_latched(topic: str, type_name: str, latched_topics: Collection[str] = ()) -> bool:
    """True for a latched topic: one of ``latched_topics`` or ``LATCHED_TOPICS``, a type only
    latched topics carry, or the UR driver's latched name under another namespace."""
    return (
        topic in latched_topics
        or topic in LATCHED_TOPICS
        or type_name in LATCHED_TYPES
        or (type_name == t.BOOL and topic.rsplit("/", 1)[-1] in LATCHED_NAMES)
    )


def offered_qos(topic: str, type_name: str, latched_topics: Collection[str] = ()) -> OfferedQos:
    """The QoS profile a topic's channel records (see the module)."""
    return LATCHED_QOS if is_latched(topic, type_name, latched_topics) else STREAM_QOS


def channel_metadata(
    topic: str, type_name: str, latched_topics: Collection[str] = ()
) -> dict[str, str]:
    """The channel metadata of a topic: ``offered_qos_profiles`` and ``topic_type_hash``.

    Raises:
        CodecError: the type is unknown.
    """
    return {
        QOS_KEY: offered_qos(topic, type_name, latched_topics).yaml(),
        TYPE_HASH_KEY: t.type_hash(type_name),
    }

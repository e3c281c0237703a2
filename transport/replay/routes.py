"""Where a replay publishes each recorded topic, and the keys it never may: a replay moves a
recording's clock, never a robot. Every route lies under the replay's own root
(``omnisurf_replay/<robot>/``, ``keys.REPLAY_ROOT``), so nothing it publishes can be taken for a
live robot's state or feedback, and a route that would leave it or intersect a command key is
refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import zenoh

from transport.wire import keys, qos, topics
from transport.wire.errors import TransportError


class ReplayError(TransportError):
    """A recording cannot be replayed (unreadable, nothing to publish, a command key)."""


@dataclass(frozen=True, slots=True)
class Route:
    """Where one recorded topic goes: its live key and QoS."""

    key: str
    stream: qos.StreamQos


def routes(robot: str, robot_feedback: bool = False) -> dict[str, Route]:
    """Recorded topic -> live key and QoS (see the module); raises ``ReplayError`` when a key
    would be a command key."""
    root = keys.REPLAY_ROOT
    out = {
        topics.STATE: Route(keys.state(robot, root), qos.STATE),
        topics.EVENTS: Route(keys.events(robot, root), qos.EVENTS),
    }
    if robot_feedback:
        ros = keys.RosTopics()
        out[topics.JOINT_STATES] = Route(
            keys.replay_ros(robot, ros.key("joint_states")), qos.BRIDGE["joint_states"]
        )
        out[topics.WRENCH] = Route(keys.replay_ros(robot, ros.key("wrench")), qos.BRIDGE["wrench"])
    for route in out.values():
        check_not_command(route.key, robot)
    return out


def command_keys(robot: str) -> list[str]:
    """Every key expression a replay must never publish on."""
    ros = keys.RosTopics()
    return [
        keys.commands(robot),
        keys.commands(robot, keys.REPLAY_ROOT),
        ros.key("arm_command"),
        ros.key("base_command"),
    ]


def check_not_command(key: str, robot: str) -> None:
    """Raises ``ReplayError`` when ``key`` is outside the replay's root or intersects a command
    key of ``robot``."""
    own = zenoh.KeyExpr(f"{keys.robot_prefix(robot, keys.REPLAY_ROOT)}/**")
    if not own.includes(zenoh.KeyExpr(key)):
        raise ReplayError(f"replay refuses to publish on {key!r}: outside its own keys ({own})")
    for forbidden in command_keys(robot):
        if zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(forbidden)):
            raise ReplayError(f"replay refuses to publish on {key!r}: a command key ({forbidden})")

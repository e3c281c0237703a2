"""Where a replay publishes each recorded topic, and the keys it never may: a replay moves a
recording's clock, never a robot, so a route that would intersect a command key is refused.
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
    out = {
        topics.STATE: Route(keys.state(robot), qos.STATE),
        topics.EVENTS: Route(keys.events(robot), qos.EVENTS),
    }
    if robot_feedback:
        ros = keys.RosTopics()
        out[topics.JOINT_STATES] = Route(ros.key("joint_states"), qos.BRIDGE["joint_states"])
        out[topics.WRENCH] = Route(ros.key("wrench"), qos.BRIDGE["wrench"])
    for route in out.values():
        check_not_command(route.key, robot)
    return out


def command_keys(robot: str) -> list[str]:
    """Every key expression a replay must never publish on."""
    ros = keys.RosTopics()
    return [keys.commands(robot), ros.key("arm_command"), ros.key("base_command")]


def check_not_command(key: str, robot: str) -> None:
    """Raises ``ReplayError`` when ``key`` intersects a command key of ``robot``."""
    for forbidden in command_keys(robot):
        if zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(forbidden)):
            raise ReplayError(f"replay refuses to publish on {key!r}: a command key ({forbidden})")

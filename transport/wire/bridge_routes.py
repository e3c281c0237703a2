"""The routes zenoh-bridge-ros2dds serves, read from its liveliness tokens, each with the ROS 2
type of the route: what a controller checks against its robot profile before any command (the
bridge does no type check of its own: it writes the bytes it is given to DDS as they are).

Token format (zenoh-plugin-ros2dds 1.x, ``src/liveliness_mgt.rs``)::

    @/<zenoh_id>/@ros2_lv/<kind>/<key>/<type>[/<qos>]

with ``/`` inside ``<key>`` and ``<type>`` escaped as ``§``; ``kind`` is ``MP`` (a ROS publisher:
the bridge publishes on ``<key>``), ``MS`` (a ROS subscriber: the bridge takes ``<key>`` to
DDS), ``SS`` / ``SC`` (service server / client), ``AS`` / ``AC`` (action server / client); the
``<qos>`` of message routes is ``<keyless>:<reliability>:<durability>:<history>,<depth>``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

SLASH = "§"
ROOT = "@ros2_lv"
KINDS = ("MP", "MS", "SS", "SC", "AS", "AC")
PUBLISHER, SUBSCRIBER = "MP", "MS"
ALL_ROUTES = f"@/*/{ROOT}/**"


@dataclass(frozen=True, slots=True)
class BridgeRoute:
    """One route of a bridge.

    Attributes:
        zenoh_id: the bridge's Zenoh id.
        kind: ``MP``, ``MS``, ``SS``, ``SC``, ``AS`` or ``AC`` (see the module).
        key: the Zenoh key of the route (``robot/robotnik_base_control/cmd_vel``).
        ros_type: its ROS 2 type (``geometry_msgs/msg/Twist``).
        qos: the QoS part of a message route ("" for services and actions).
    """

    zenoh_id: str
    kind: str
    key: str
    ros_type: str
    qos: str = ""


def escape(text: str) -> str:
    """A key or type as it appears inside a token."""
    return text.replace("/", SLASH)


def token_key(zenoh_id: str, kind: str, key: str, ros_type: str, qos: str = ":::") -> str:
    """The token key a bridge declares for a route (the simulated gateway declares these)."""
    if kind not in KINDS:
        raise ValueError(f"route kind {kind!r}: allowed {', '.join(KINDS)}")
    parts = ["@", zenoh_id, ROOT, kind, escape(key), escape(ros_type)]
    if kind in (PUBLISHER, SUBSCRIBER):
        parts.append(qos)
    return "/".join(parts)


def parse_token(key: str) -> BridgeRoute | None:
    """The route of a liveliness token key, or None when the key is not a bridge route token."""
    parts = str(key).split("/")
    if len(parts) < 6 or parts[0] != "@" or parts[2] != ROOT or parts[3] not in KINDS:
        return None
    kind = parts[3]
    message = kind in (PUBLISHER, SUBSCRIBER)
    if len(parts) != (7 if message else 6):
        return None
    route_key = parts[4].replace(SLASH, "/")
    ros_type = parts[5].replace(SLASH, "/")
    return BridgeRoute(parts[1], kind, route_key, ros_type, parts[6] if message else "")


def discover_routes(session: Any, timeout: float = 2.0) -> list[BridgeRoute]:
    """Every route the bridges reachable from ``session`` serve now (a liveliness query)."""
    replies = session.liveliness().get(ALL_ROUTES, timeout=timeout)
    return routes_of(str(r.ok.key_expr) for r in replies if r.ok is not None)


def routes_of(token_keys: Iterable[str]) -> list[BridgeRoute]:
    """The routes among token keys (others ignored)."""
    return [r for r in (parse_token(k) for k in token_keys) if r is not None]


def type_mismatches(
    routes: Iterable[BridgeRoute], kind: str, expected: dict[str, str]
) -> list[str]:
    """Why the routes of ``kind`` disagree with ``expected`` (key -> ROS type): one sentence per
    key whose route is missing or has another type; empty when every key matches.

    A key served with two types (two bridges, or two DDS writers) is a mismatch too.
    """
    seen: dict[str, set[str]] = {}
    for r in routes:
        if r.kind == kind:
            seen.setdefault(r.key, set()).add(r.ros_type)
    role = {
        PUBLISHER: "ROS publisher",
        SUBSCRIBER: "ROS subscriber",
        "SS": "ROS service server",
        "SC": "ROS service client",
        "AS": "ROS action server",
        "AC": "ROS action client",
    }[kind]
    out = []
    for key, want in expected.items():
        have = seen.get(key)
        if not have:
            out.append(f"{key}: the bridge shows no {role} (the profile says {want})")
        elif have != {want}:
            out.append(f"{key}: the robot has {', '.join(sorted(have))}, the profile says {want}")
    return out

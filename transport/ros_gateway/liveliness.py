"""What ``RosRobot`` learns from liveliness tokens: the routes the bridge serves now, with their
ROS types (``transport.wire.bridge_routes``), and whether the safety relay is there.

Both are liveliness subscribers with history: the tokens alive when the subscriber is declared
are reported at once, those of a bridge or relay reached later when it is reached, and a token
is deleted when its session ends (also when it is killed: the Zenoh session's lease expires).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import zenoh

from transport.wire.bridge_routes import (
    ALL_ROUTES,
    PUBLISHER,
    SUBSCRIBER,
    BridgeRoute,
    parse_token,
    type_mismatches,
)


@dataclass(frozen=True, slots=True)
class RouteCheck:
    """The bridge's routes against what the robot's config expects.

    Attributes:
        wrong: one sentence per key served with another type ("<key>: the robot has X, the
            profile says Y"): never command.
        missing: one sentence per key the bridge does not serve (yet).
    """

    wrong: tuple[str, ...]
    missing: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Every expected route is served with its type."""
        return not (self.wrong or self.missing)


class RouteWatch:
    """The bridge routes alive now, kept from the bridges' liveliness tokens.

    Args:
        session: an open Zenoh session joined to the bridge.
    """

    def __init__(self, session: zenoh.Session) -> None:
        self._lock = threading.Lock()
        self._routes: dict[str, BridgeRoute] = {}  # token key -> route
        self.version = 0  # counts the changes
        self._sub = session.liveliness().declare_subscriber(ALL_ROUTES, self._on, history=True)

    def _on(self, sample: Any) -> None:
        key = str(sample.key_expr)
        route = parse_token(key)
        if route is None:
            return
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._routes.pop(key, None)
            else:
                self._routes[key] = route
            self.version += 1

    def routes(self) -> list[BridgeRoute]:
        """The routes alive now."""
        with self._lock:
            return list(self._routes.values())

    def check(self, commanded: dict[str, str], published: dict[str, str]) -> RouteCheck:
        """The routes against ``commanded`` (key -> type of the MS routes) and ``published``
        (key -> type of the MP routes)."""
        routes = self.routes()
        wrong: list[str] = []
        missing: list[str] = []
        for kind, expected in ((SUBSCRIBER, commanded), (PUBLISHER, published)):
            served = {r.key for r in routes if r.kind == kind}
            wrong += type_mismatches(
                routes, kind, {k: v for k, v in expected.items() if k in served}
            )
            missing += type_mismatches(
                routes, kind, {k: v for k, v in expected.items() if k not in served}
            )
        return RouteCheck(tuple(wrong), tuple(missing))

    def close(self) -> None:
        """Undeclares the subscriber."""
        self._sub.undeclare()


class RelayWatch:
    """Whether a safety relay's liveliness token (``keys.relay_alive``) is alive.

    Args:
        session: an open Zenoh session joined to the relay.
        key: the relay's token key.
    """

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.key = key
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        self._sub = session.liveliness().declare_subscriber(key, self._on, history=True)

    def _on(self, sample: Any) -> None:
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._alive.discard(str(sample.key_expr))
            else:
                self._alive.add(str(sample.key_expr))

    @property
    def present(self) -> bool:
        """A relay's token is alive."""
        with self._lock:
            return bool(self._alive)

    def close(self) -> None:
        """Undeclares the subscriber."""
        self._sub.undeclare()


__all__ = ["RelayWatch", "RouteCheck", "RouteWatch"]

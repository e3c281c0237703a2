"""Latched ROS topics (reliable + transient-local, published on change: the UR driver's
``robot_mode``, ``safety_mode`` and ``robot_program_running``) read as zenoh-bridge-ros2dds
serves them.

Since bridge 1.5.1 a transient-local route is an ``AdvancedPublisher`` whose cache answers under
``<key>/@adv/...`` (zenoh-plugin-ros2dds ``src/route_publisher.rs``: ``.cache(...)`` and
``.publisher_detection()``); a plain ``get(key)`` gets nothing. An ``AdvancedSubscriber`` with
history and late-publisher detection fetches the cached sample when it joins, and again from a
publisher that appears after it, so a controller started after the robot still reads the modes.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh.ext as zext

from transport.wire import codec


class LatchedTopic:
    """The newest sample of one latched topic.

    Args:
        session: an open Zenoh session joined to the bridge.
        key: the topic's bridge key.
        type_name: its ROS type (payloads are decoded as it: the bridge sets no encoding).
        on_value: called with each decoded message (on a Zenoh thread).
        clock: the receive-time clock [s].

    Attributes:
        value: the newest decoded message, None until one arrived.
        received_at: when it arrived (``clock``), NaN until then.
        refused: the reason the newest bad sample was refused ("" when none was).
    """

    def __init__(
        self,
        session: Any,
        key: str,
        type_name: str,
        on_value: Callable[[Any], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.key = key
        self.type_name = type_name
        self.value: Any = None
        self.received_at = float("nan")
        self.refused = ""
        self._on_value = on_value
        self._clock = clock
        self._lock = threading.Lock()
        self._sub = zext.declare_advanced_subscriber(
            session,
            key,
            self._on_sample,
            history=zext.HistoryConfig(detect_late_publishers=True),
        )

    def _on_sample(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, self.type_name)
        with self._lock:
            if msg is None:
                self.refused = reason
                return
            self.value, self.received_at = msg, self._clock()
        if self._on_value is not None:
            self._on_value(msg)

    def wait(self, timeout: float) -> Any:
        """The value, waiting up to ``timeout`` [s] for a first one (None if none came)."""
        deadline = time.monotonic() + timeout
        while self.value is None and time.monotonic() < deadline:
            time.sleep(0.005)
        return self.value

    def close(self) -> None:
        """Undeclares the subscriber."""
        self._sub.undeclare()


def latched_publisher(session: Any, key: str) -> Any:
    """A publisher serving a latched topic as the bridge does (a cache of the last sample,
    answered to late subscribers, and publisher detection): for the simulated gateway."""
    return zext.declare_advanced_publisher(
        session, key, cache=zext.CacheConfig(max_samples=1), publisher_detection=True
    )

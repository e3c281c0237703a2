"""The relay's reports: ``ControllerEvent`` on ``omnisurf/<robot>/relay/events`` and a line on
stderr, both from a thread of their own, so the watchdog and the command callbacks never wait on
a blocking put (events are ``BLOCK``) or on a full stderr pipe."""

from __future__ import annotations

import contextlib
import logging
import queue
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TextIO

from transport.wire import codec, keys, qos
from transport.wire import msgtypes as t
from transport.wire.controller_messages import event_msg

_log = logging.getLogger(__name__)
_QUEUE = 256


class Reporter:
    """Publishes the relay's events off the caller's thread; a full queue drops and counts.

    Args:
        session: the Zenoh session.
        robot: the robot name (the key's ``<robot>``).
        stream: where each event is written as a line (None: nowhere).
        clock: the stamp of the events [s].
    """

    def __init__(
        self,
        session: Any,
        robot: str,
        stream: TextIO | None = sys.stderr,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._pub = session.declare_publisher(
            keys.relay_events(robot),
            encoding=codec.encoding_of(t.CONTROLLER_EVENT),
            **qos.EVENTS.publisher_options(),
        )
        self._stream = stream
        self._clock = clock
        self._queue: queue.Queue[tuple[str, str] | None] = queue.Queue(_QUEUE)
        self.dropped = 0
        self.sent = 0
        self._thread = threading.Thread(target=self._run, name="relay-reporter", daemon=True)
        self._thread.start()

    def report(self, level: str, text: str) -> None:
        """Queues one event (info, warn or fault); never blocks."""
        try:
            self._queue.put_nowait((level, text))
        except queue.Full:
            self.dropped += 1

    def close(self, timeout: float = 1.0) -> None:
        """Sends what is queued (up to ``timeout`` [s]) and stops the thread."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self._queue.put(None, timeout=max(0.0, deadline - time.monotonic()))
                break
            except queue.Full:
                if time.monotonic() >= deadline:
                    break
        self._thread.join(max(0.0, deadline - time.monotonic()))
        try:
            self._pub.undeclare()
        except Exception:  # the session may be closing
            _log.debug("relay events publisher already gone", exc_info=True)

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            level, text = item
            if self._stream is not None:
                # a closed or broken stderr is no reason to stop
                with contextlib.suppress(OSError, ValueError):
                    print(f"omnisurf relay: {level}: {text}", file=self._stream, flush=True)
            try:
                self._pub.put(codec.encode(event_msg(text, stamp=self._clock(), level=level)))
                self.sent += 1
            except Exception:  # the session may be closing; a report is never worth a crash
                _log.debug("relay event not sent: %s", text, exc_info=True)


__all__ = ["Reporter"]

"""The controller service's outgoing side: what the loop thread hands over, and the thread that
builds, encodes and publishes it.

The 2 ms loop never waits on Zenoh. Every ``decimation``-th tick it takes a ``StateSnapshot``
(references to the tick's immutable feedback and result, plus the contact pose, which needs the
loop thread's kinematics and is cheap) and drops it into a size-1 slot; events go into a bounded
FIFO. The publisher thread builds the ``ControllerState``, encodes it and puts it: building and
encoding are many times the snapshot's cost, which is why they stay off the loop thread
(docs/performance.md gives the figures). A slow publish (Zenoh puts have multi-ms tails) only
means the slot's snapshot is replaced by a newer one: state is keep-newest end to end, and the
replacement is counted. Events are never replaced; they are published before the state of the
same wake-up.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from controller.robot_io import Feedback
from controller.tracker import StepResult
from transport.service import state_messages
from transport.wire import codec, controller_messages

log = logging.getLogger(__name__)

MAX_EVENTS = 1000  # events waiting to be published; older ones are dropped beyond this

# Called with (what: "state" or "events", the bytes put, their stamp [s]) after each put.
OnPut = Callable[[str, bytes, float], None]


@dataclass(frozen=True, slots=True)
class StateSnapshot:
    """What one published ``ControllerState`` is built from (taken on the loop thread).

    Attributes:
        feedback: the reading the tick used (stamp on the controller clock).
        result: what the tick commanded.
        T_odom_contact: contact-point pose in odom (4, 4) [m].
        force_setpoint: the setpoint in force [N].
        operator_base: the operator's base command the law holds (v_x, v_y [m/s], ω [rad/s]).
        tick: ticks run so far.
    """

    feedback: Feedback
    result: StepResult
    T_odom_contact: np.ndarray
    force_setpoint: float
    operator_base: np.ndarray
    tick: int

    def message(self) -> Any:
        """The ``ControllerState`` message."""
        return state_messages.step_result_to_state_msg(
            self.feedback,
            self.result,
            T_odom_contact=self.T_odom_contact,
            force_setpoint=self.force_setpoint,
            operator_base_velocity=self.operator_base,
            tick=self.tick,
        )


@dataclass(frozen=True, slots=True)
class Event:
    """One ``ControllerEvent`` to publish: ``text``, stamp [s] (controller clock), level or None
    for ``transport.service.state_messages.event_level(text)``."""

    text: str
    stamp: float
    level: str | None = None


class Outbox:
    """The hand-over between producers (loop thread, Zenoh callbacks) and the publisher thread.

    Attributes:
        replaced: snapshots replaced before they were published (the publisher was busy).
        dropped_events: events dropped because ``MAX_EVENTS`` were waiting.
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._state: StateSnapshot | None = None
        self._events: deque[Event] = deque()
        self._closed = False
        self.replaced = 0
        self.dropped_events = 0

    def offer_state(self, snapshot: StateSnapshot) -> None:
        """Replaces the waiting snapshot (never blocks beyond a short lock)."""
        with self._cond:
            if self._state is not None:
                self.replaced += 1
            self._state = snapshot
            self._cond.notify()

    def add_event(self, event: Event) -> None:
        """Queues an event (FIFO)."""
        with self._cond:
            if len(self._events) >= MAX_EVENTS:
                self._events.popleft()
                self.dropped_events += 1
            self._events.append(event)
            self._cond.notify()

    def close(self) -> None:
        """Lets the publisher thread finish once the queued events are out."""
        with self._cond:
            self._closed = True
            self._cond.notify()

    def take(self, timeout: float) -> tuple[StateSnapshot | None, list[Event], bool]:
        """Waits up to ``timeout`` [s] for work: (snapshot or None, events, closed)."""
        with self._cond:
            if self._state is None and not self._events and not self._closed:
                self._cond.wait(timeout)
            state, self._state = self._state, None
            events = list(self._events)
            self._events.clear()
            return state, events, self._closed


class StatePublisher(threading.Thread):
    """Publishes what arrives in an ``Outbox``: events, then the newest state.

    Args:
        outbox: where the work comes from.
        state_pub: the ``Publisher`` of the state key (state QoS).
        events_pub: the ``Publisher`` of the events key (events QoS).
        on_put: told of every put (the session recording), or None.
    """

    def __init__(
        self, outbox: Outbox, state_pub: Any, events_pub: Any, on_put: OnPut | None = None
    ) -> None:
        super().__init__(name="omnisurf-state-publisher", daemon=True)
        self.outbox = outbox
        self._state_pub = state_pub
        self._events_pub = events_pub
        self._on_put = on_put
        self.published = 0  # state samples put
        self.errors = 0  # puts or builds that failed

    def run(self) -> None:
        while True:
            snapshot, events, closed = self.outbox.take(timeout=0.1)
            for event in events:
                self._put(
                    self._events_pub,
                    lambda e=event: controller_messages.event_msg(
                        e.text, stamp=e.stamp, level=e.level
                    ),
                    "events",
                    event.stamp,
                )
            if snapshot is not None and self._put(
                self._state_pub, snapshot.message, "state", snapshot.feedback.stamp
            ):
                self.published += 1
            if closed and snapshot is None and not events:
                return

    def _put(self, publisher: Any, build: Any, what: str, stamp: float) -> bool:
        try:
            data = codec.encode(build())
            publisher.put(data)
            if self._on_put is not None:
                self._on_put(what, data, stamp)
            return True
        except Exception as exc:  # a closed session, a bad value: report, keep publishing
            self.errors += 1
            if self.errors <= 10:
                log.warning("controller service: publishing failed: %s", exc)
            return False

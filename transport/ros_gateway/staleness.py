"""When a robot feedback stream counts as lost: the newest value of each stream with its receive
time, and the rule that judges it once per control tick.

The rule: a stream is stale when its newest sample is older than ``after`` (controller clock,
receive time) *and* the last ``ticks`` reads in a row found no new sample. Either half alone
misjudges on a loaded machine:

- time alone trips when this process was not scheduled: after a 30 ms stall of the whole
  process the first read finds a 30 ms old sample, while the samples sent meanwhile are queued
  in the socket and arrive within the next tick or two;
- ticks alone trip when the loop runs late: ten overrun ticks can be 20 ms or 200 ms.

A real loss (the driver, the bridge or the link stopped) satisfies both within
``max(after, ticks × period)`` plus the loop's own lateness; a hiccup of the sender shorter than
``after`` or fewer than ``ticks`` reads never does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


class Latest:
    """The newest value of one stream and when it arrived (controller clock).

    Written by the receiving thread under the owner's lock (``store``); ``tick`` is called by
    the loop thread once per read.
    """

    __slots__ = ("value", "arrived", "count", "seen", "idle_reads")

    def __init__(self) -> None:
        self.value: Any = None
        self.arrived = -float("inf")  # receive time of ``value`` [s]
        self.count = 0  # samples received
        self.seen = 0  # count at the last read
        self.idle_reads = 0  # consecutive reads without a new sample

    def store(self, value: Any, now: float) -> None:
        """A new sample received at ``now`` [s]."""
        self.value, self.arrived = value, now
        self.count += 1

    def tick(self) -> None:
        """One read: counts reads in a row that found no new sample."""
        self.idle_reads = 0 if self.count != self.seen else self.idle_reads + 1
        self.seen = self.count


@dataclass(frozen=True, slots=True)
class StaleRule:
    """Stale: no new sample for ``ticks`` reads in a row and the newest older than ``after``.

    Attributes:
        after: age of the newest sample beyond which the stream may be stale [s].
        ticks: reads in a row without a new sample needed as well (0: time alone).
    """

    after: float
    ticks: int

    def __post_init__(self) -> None:
        if not self.after > 0.0 or self.ticks < 0:
            raise ValueError(
                f"staleness rule after={self.after} s, ticks={self.ticks}: allowed after > 0, "
                "ticks >= 0"
            )

    def stale(self, slot: Latest, now: float) -> bool:
        """Whether ``slot`` is stale at ``now`` [s] (call after ``slot.tick()``)."""
        return now - slot.arrived > self.after and slot.idle_reads >= self.ticks

    def describe(self, name: str, slot: Latest, now: float) -> str:
        """Why ``slot`` is stale, naming the stream, its age and the rule."""
        return (
            f"{name} stale: no new sample for {(now - slot.arrived) * 1e3:.1f} ms and "
            f"{slot.idle_reads} ticks (allowed {self.after * 1e3:.0f} ms or {self.ticks} ticks)"
        )

"""Telling a seek from a replay's status stream, so the console forgets what it drew from
another stretch of the recording (plots, trace, coverage).

A replay's position moves only forward while it plays, at most ``speed`` recorded seconds per
second of the replayer's clock, and stands still while paused. Between two statuses it
``JUMPED`` when it went back (a seek back, a play that starts over at the end) or forward further
than playing could have taken it (a seek forward); otherwise it ``MOVED``. A status stamped
before the last one arrived ``LATE`` (statuses leave from several threads): it says nothing new.
Pure: the statuses carry the replayer's clock, so no clock is read here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

JUMPED, MOVED, LATE = "jumped", "moved", "late"

BACK_SLACK = 0.01  # [s] of recording: a smaller step back is rounding, not a seek
FORWARD_SLACK = 0.25  # [s] of recording beyond what playing explains: a seek forward
REORDER_WINDOW = 1.0  # [s] a status older than this is another replayer's clock, not late


@dataclass(frozen=True, slots=True)
class StatusPoint:
    """Where a ReplayStatus puts the replay.

    Attributes:
        position: from the recording's first message [s].
        speed: recorded seconds per second.
        paused: the position stands still.
        stamp: the status's header stamp (the replayer's monotonic clock) [s].
        file_name: the recording's file name.
    """

    position: float
    speed: float
    paused: bool
    stamp: float
    file_name: str = ""

    @staticmethod
    def of(status: Any) -> StatusPoint:
        """The point of a decoded ReplayStatus."""
        stamp = status.header.stamp.sec + status.header.stamp.nanosec * 1e-9
        return StatusPoint(
            float(status.position),
            float(status.speed),
            bool(status.paused),
            stamp,
            str(status.file_name),
        )


def classify(last: StatusPoint | None, new: StatusPoint) -> str:
    """``JUMPED``, ``MOVED`` or ``LATE`` (see the module) for ``new`` after ``last`` (None: the
    first status, ``MOVED``)."""
    if last is None:
        return MOVED
    if new.file_name != last.file_name:
        return JUMPED  # another recording
    elapsed = new.stamp - last.stamp  # [s]
    if -REORDER_WINDOW < elapsed < 0.0:
        return LATE
    if new.position < last.position - BACK_SLACK:
        return JUMPED
    # Paused at both ends: it stood still (a play and a pause in between would be one more
    # forget than needed, never a missed one).
    reach = 0.0 if last.paused and new.paused else max(last.speed, new.speed) * max(elapsed, 0.0)
    if new.position > last.position + reach + FORWARD_SLACK:
        return JUMPED
    return MOVED

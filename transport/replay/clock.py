"""The clock of a replay: where it is in its recording, as a function of wall time.

While playing, the position advances at ``speed`` recorded seconds per wall second; pause, a
new speed and a seek re-anchor it, so the position is continuous across a pause or a change of
speed and jumps only on a seek. Pure: every method takes the wall time ``now`` [s] (any
monotonic clock), so its arithmetic is tested without threads or sleeping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from transport.wire.errors import TransportError

MIN_SPEED = 0.05
MAX_SPEED = 20.0


class ReplayClockError(TransportError, ValueError):
    """A speed or position out of its range (the message names it and the range)."""


@dataclass
class ReplayClock:
    """Position in a recording of ``duration`` seconds.

    Attributes:
        duration: length of the recording, first to last message [s].
        speed: recorded seconds per wall second.
        paused: the position does not advance.
        seeks: how many seeks happened (a reader restarts when it changes).
    """

    duration: float
    speed: float = 1.0
    paused: bool = False
    seeks: int = 0
    _anchor_position: float = 0.0
    _anchor_wall: float = 0.0

    def __post_init__(self) -> None:
        check_speed(self.speed)

    @staticmethod
    def start(
        duration: float, now: float, position: float = 0.0, speed: float = 1.0, paused: bool = False
    ) -> ReplayClock:
        """A clock at ``position`` [s] at wall time ``now`` [s]."""
        clock = ReplayClock(duration=max(0.0, float(duration)), speed=speed, paused=paused)
        clock._anchor_position = clock.clip(position)
        clock._anchor_wall = now
        return clock

    @property
    def anchor(self) -> float:
        """The position of the last start, seek, pause or speed change [s] (a seek's target)."""
        return self._anchor_position

    def clip(self, position: float) -> float:
        """``position`` within [0, duration]."""
        return min(max(0.0, float(position)), self.duration)

    def position(self, now: float) -> float:
        """Where the replay is at wall time ``now`` [s] (not clipped at the end: a replay that
        waits for its last message runs past it for a moment)."""
        if self.paused:
            return self._anchor_position
        return self._anchor_position + (now - self._anchor_wall) * self.speed

    def due(self, position: float) -> float:
        """The wall time [s] at which ``position`` is reached; ``inf`` while paused."""
        if self.paused:
            return math.inf
        return self._anchor_wall + (position - self._anchor_position) / self.speed

    def restart_at(self, now: float) -> None:
        """Keeps the position and counts wall time from ``now`` (the replay starts only once a
        subscriber is there): the wall time before ``now`` does not count."""
        self._anchor_wall = now

    def play(self, now: float) -> None:
        """Resumes from where it was paused."""
        if self.paused:
            self._anchor_wall = now
            self.paused = False

    def pause(self, now: float) -> None:
        """Stops the position where it is now."""
        if not self.paused:
            self._anchor_position = self.clip(self.position(now))
            self.paused = True

    def set_speed(self, speed: float, now: float) -> None:
        """Changes the speed from now on (the position stays continuous).

        Raises:
            ReplayClockError: speed outside [MIN_SPEED, MAX_SPEED].
        """
        check_speed(speed)
        self._anchor_position = self.position(now)
        self._anchor_wall = now
        self.speed = float(speed)

    def seek(self, position: float, now: float) -> float:
        """Jumps to ``position`` [s] (clipped to [0, duration]); returns the new position.

        Raises:
            ReplayClockError: ``position`` is not a finite number.
        """
        if not math.isfinite(position):
            raise ReplayClockError(f"seek position {position}: allowed a finite number of seconds")
        self._anchor_position = self.clip(position)
        self._anchor_wall = now
        self.seeks += 1
        return self._anchor_position


def check_speed(speed: float) -> None:
    """Raises ``ReplayClockError`` unless ``MIN_SPEED <= speed <= MAX_SPEED``."""
    if not (math.isfinite(speed) and MIN_SPEED <= speed <= MAX_SPEED):
        raise ReplayClockError(f"speed {speed}: allowed {MIN_SPEED} to {MAX_SPEED}")

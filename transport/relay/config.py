"""The relay's settings, state and counts, and its timing constants."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from transport.wire import keys
from transport.wire.errors import TransportError
from transport.wire.robot_profile import RELAY_TIMEOUT_RANGE, RobotProfile

PERIOD = 0.002  # the arm's command period, 500 Hz [s]
BASE_EVERY = 5  # zeros on the base every this many periods (100 Hz)
ZERO_FOR = 1.0  # zeros are sent this long after a stop [s]
HELD_POLL = 0.1  # the watchdog's sleep while nothing is due [s]
REPORT_EVERY = 1.0  # repeated warnings (refusals while stopped, clamping) at most this often [s]
CLOSE_ZEROS = 3  # zeros sent on close, one period apart
STREAMS = ("arm", "base")
RT_PRIORITY = 10  # SCHED_FIFO priority of the relay's threads (the UR driver's control thread: 50)


class RelayError(TransportError, ValueError):
    """A relay setting is not allowed."""


class State(enum.Enum):
    """What the relay does with the robot's command keys."""

    FORWARDING = "forwarding"  # each valid command goes out at once
    ZEROING = "zeroing"  # stopped: zeros at the command rate, for ZERO_FOR
    HELD = "held"  # stopped, zeros sent: silent until fresh commands and the token
    CLOSED = "closed"


@dataclass(frozen=True, slots=True)
class RelayConfig:
    """The relay's settings.

    Attributes:
        profile: the robot's profile (command topics, limits, default timeout, name).
        timeout: no valid command on a stream for this long stops the robot [s], in
            ``RELAY_TIMEOUT_RANGE``; None: the profile's ``relay.timeout``.
        robot: the ``<robot>`` of the relay's and the controller's keys; None: the profile's
            name.
        realtime: try a real-time priority (SCHED_FIFO) for the watchdog thread.
    """

    profile: RobotProfile
    timeout: float | None = None
    robot: str | None = None
    realtime: bool = True

    def __post_init__(self) -> None:
        lo, hi = RELAY_TIMEOUT_RANGE
        value = self.timeout
        if value is not None and not (isinstance(value, int | float) and lo <= value <= hi):
            raise RelayError(f"timeout {value!r} s is not allowed: [{lo:.3f}, {hi:.3f}] s")
        keys.check_name("robot name", self.robot_name)

    @property
    def watch_timeout(self) -> float:
        """The timeout in effect [s]."""
        return float(self.timeout) if self.timeout is not None else self.profile.relay_timeout

    @property
    def robot_name(self) -> str:
        """The robot name of the keys."""
        return self.robot if self.robot is not None else self.profile.name


@dataclass(slots=True)
class RelayStats:
    """What the relay did (counts since start)."""

    forwarded: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STREAMS, 0))
    refused: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STREAMS, 0))
    clamped: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STREAMS, 0))
    zeros: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STREAMS, 0))
    stops: list[str] = field(default_factory=list)
    errors: int = 0
    realtime: bool = False
    late_max: float = 0.0  # the watchdog's latest wake-up past a deadline [s]
    late_over_period: int = 0  # wake-ups later than one period


__all__ = [
    "BASE_EVERY",
    "CLOSE_ZEROS",
    "HELD_POLL",
    "PERIOD",
    "REPORT_EVERY",
    "RT_PRIORITY",
    "STREAMS",
    "ZERO_FOR",
    "RelayConfig",
    "RelayError",
    "RelayStats",
    "State",
]

"""What the controller status reports about the robot itself: its fault, kept until a reset,
and the UR's safety mode, robot mode and speed scaling as last received.

A robot fault (feedback stopped arriving, the safety mode left NORMAL, the robot mode left
RUNNING) zeroes every command at once (``transport.ros_gateway.robot``) and E-stops the loop. The
robot may recover by itself a few milliseconds later, yet the operator must still learn what
happened: ``FaultReport`` keeps the first fault until a reset request arrives *and* the robot is
fine again, so a 10 Hz status never misses a 2 ms fault and a reset during the fault does not
hide it.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from transport.wire.validate import FAULT_KINDS, FAULT_NONE

MAX_REASON = 400  # characters of a reason carried in the status (its message is 2 KiB at most)


@dataclass(frozen=True, slots=True)
class RobotFault:
    """One robot fault.

    Attributes:
        kind: ``feedback_stale``, ``safety_mode`` or ``robot_mode``.
        reason: what was wrong, naming the stream and its age or the mode value.
        stamp: when it appeared, controller clock [s].
    """

    kind: str
    reason: str
    stamp: float

    def __post_init__(self) -> None:
        allowed = FAULT_KINDS[1:]
        if self.kind not in allowed:
            raise ValueError(f"robot fault kind {self.kind!r}: allowed {', '.join(allowed)}")


@dataclass(frozen=True, slots=True)
class RobotHealth:
    """The robot as the status shows it.

    Attributes:
        fault: the fault kept until a reset, or None.
        active: the fault's condition still holds now (a reset cannot clear it yet).
        safety_mode: UR safety mode name as last received (``NORMAL``); "" when none arrived.
        robot_mode: UR robot mode name as last received (``RUNNING``); "" when none arrived.
        speed_scaling: speed scaling as last received, fraction [0, 1]; NaN when none arrived.
    """

    fault: RobotFault | None = None
    active: bool = False
    safety_mode: str = ""
    robot_mode: str = ""
    speed_scaling: float = math.nan

    @property
    def fault_kind(self) -> str:
        """The fault's kind, ``none`` without one."""
        return self.fault.kind if self.fault is not None else FAULT_NONE

    @property
    def fault_reason(self) -> str:
        """The fault's reason (at most ``MAX_REASON`` characters), "" without one."""
        return self.fault.reason[:MAX_REASON] if self.fault is not None else ""


# The simulated robot: always in NORMAL safety mode, RUNNING, at full speed.
SIM_HEALTH = RobotHealth(safety_mode="NORMAL", robot_mode="RUNNING", speed_scaling=1.0)


@runtime_checkable
class HealthSource(Protocol):
    """A robot that reports its health (``transport.ros_gateway.robot.RosRobot``)."""

    def health(self) -> RobotHealth:
        """The robot's health now (any thread)."""
        ...

    def reset_fault(self) -> bool:
        """Forgets the kept fault if its condition is gone; True when nothing is kept now."""
        ...


class FaultReport:
    """The first fault since the last successful reset (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._fault: RobotFault | None = None

    def raise_fault(self, fault: RobotFault) -> bool:
        """Keeps ``fault`` unless one is kept already; True when it was kept."""
        with self._lock:
            if self._fault is not None:
                return False
            self._fault = fault
            return True

    def reset(self, active: bool) -> bool:
        """A reset request: forgets the fault unless its condition is still ``active``; True
        when nothing is kept now."""
        with self._lock:
            if not active:
                self._fault = None
            return self._fault is None

    @property
    def fault(self) -> RobotFault | None:
        """The kept fault, or None."""
        return self._fault

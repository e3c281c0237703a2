"""The gate between the operator key and the control loop: order, clocks and refusal counts.

Only commands that passed the lease (``transport.service.lease``: the lease's token) reach the
gate, and the gate keys everything it keeps by the lease they came under: the lease's public id,
never the self-declared ``console_id``. So nobody but the holder can touch the holder's order or
clock state (a command of another session naming the holder, with any seq up to 2^64 − 1, is
refused before it gets here), and a new lease starts both over.

Stamps. A console stamps each ``OperatorCommand`` with its own monotonic clock; the tracker
compares input stamps with feedback stamps (the controller's monotonic clock) to decide
staleness, the deadman of ``controller.operator_timeout``. The gate maps a console stamp onto the
controller clock with a per-lease offset, estimated as the smallest ``arrival − stamp`` seen
over the last 5-10 s (a windowed minimum, so clock drift and a console restart are followed):

- the fastest delivery defines "on time": a sample that sat in a queue or a stalled network
  arrives as old as it is, and the tracker ramps to zero on it instead of obeying late input;
- a mapped stamp is never later than the arrival, so no console clock, however wrong, can keep
  its input fresh: the deadman always sees how long ago something really arrived;
- across console clocks nothing is assumed (no shared clock, no NTP).

Order. ``seq`` must increase within a lease; an old or repeated number is refused here (a replay
or a reordered packet). The loop receives its own increasing numbers, so a console that takes
the lease after another, or re-acquires after a restart, starts over without being refused by
the tracker's own order check (which stays as a backstop).

Latency. For each admitted input the gate remembers the console's original ``header.stamp`` under
the loop seq it handed on (the last ``SENT_KEPT``), so the service can report, for the input in
force, when the console sent it and when the loop first used it (``sent_stamp``).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

from controller.robot_io import OperatorInput
from transport.service.operator_requests import msg_to_operator_input
from transport.wire.geometry import seconds

OFFSET_WINDOW = 5.0  # one bucket of the windowed minimum [s]; the minimum spans 1-2 buckets
SENT_KEPT = 64  # console stamps remembered by loop seq (the loop takes the newest)


LEASES_KEPT = 4  # leases whose order and clock are kept (one is in force at a time)


@dataclass
class _LeaseClock:
    """Order and clock offset of the commands under one lease."""

    last_seq: int = -1
    bucket_start: float = 0.0
    current: float = float("inf")  # minimum of arrival − stamp in this bucket [s]
    previous: float = float("inf")  # ... in the bucket before

    def offset(self, arrival: float, stamp: float) -> float:
        """Controller clock − console clock [s], the windowed minimum including this sample."""
        if arrival - self.bucket_start >= OFFSET_WINDOW:
            self.previous, self.current, self.bucket_start = self.current, float("inf"), arrival
        self.current = min(self.current, arrival - stamp)
        return min(self.current, self.previous)


@dataclass
class OperatorGate:
    """Admits operator commands into the loop (thread-safe).

    Attributes:
        refusals: refused samples so far, per reason class (``decode``, ``lease``,
            ``sequence``, ``shutdown``).
        last_reasons: the latest full reason text per reason class.
    """

    refusals: dict[str, int] = field(default_factory=dict)
    last_reasons: dict[str, str] = field(default_factory=dict)
    _leases: OrderedDict[str, _LeaseClock] = field(default_factory=OrderedDict)
    _loop_seq: int = 0
    _last_stamp: float = float("-inf")
    _sent: OrderedDict[int, float] = field(default_factory=OrderedDict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def admit(self, msg: Any, arrival: float, lease_id: str) -> tuple[OperatorInput | None, str]:
        """The loop's input for a decoded ``OperatorCommand`` that arrived at ``arrival``.

        Args:
            msg: the command (already through ``decode_safe`` and the lease check).
            arrival: when it arrived, on the controller's monotonic clock [s].
            lease_id: the public id of the lease whose token it carried
                (``transport.service.lease.Lease.check``).

        Returns:
            (input on the controller clock with the loop's own seq, "") or (None, reason); a
            refusal is counted under ``sequence``.
        """
        with self._lock:
            clock = self._leases.get(lease_id)
            if clock is None:
                while len(self._leases) >= LEASES_KEPT:
                    self._leases.popitem(last=False)
                clock = self._leases[lease_id] = _LeaseClock(bucket_start=arrival)
            seq = int(msg.seq)
            if seq <= clock.last_seq:
                reason = (
                    f"operator command seq {seq} from console {msg.console_id!r} is not after "
                    f"{clock.last_seq} of its lease: old, reordered or replayed"
                )
                self._count("sequence", reason)
                return None, reason
            clock.last_seq = seq
            stamp = seconds(msg.header.stamp)
            offset = clock.offset(arrival, stamp)
            op = msg_to_operator_input(msg, clock_offset=offset)
            # Never before the last input handed on (the tracker refuses older stamps), and by
            # construction of the offset never after the arrival.
            mapped = max(op.stamp, self._last_stamp)
            self._last_stamp = mapped
            self._loop_seq += 1
            self._sent[self._loop_seq] = stamp
            if len(self._sent) > SENT_KEPT:
                self._sent.popitem(last=False)
            admitted = OperatorInput(
                op.tool_velocity, op.base_velocity, mapped, self._loop_seq, enabled=op.enabled
            )
            return admitted, ""

    def sent_stamp(self, loop_seq: int) -> float | None:
        """The console's original ``header.stamp`` [s] (its own clock) of the input handed to the
        loop as ``loop_seq``; None if unknown (not from this gate, or long gone)."""
        with self._lock:
            return self._sent.get(loop_seq)

    def refuse(self, kind: str, reason: str) -> None:
        """Counts a sample refused before the gate (decode, lease, shutdown)."""
        with self._lock:
            self._count(kind, reason)

    def total(self) -> int:
        """Refused samples of every class so far."""
        with self._lock:
            return sum(self.refusals.values())

    def snapshot(self) -> tuple[dict[str, int], dict[str, str]]:
        """Copies of the counts and the latest reasons per class."""
        with self._lock:
            return dict(self.refusals), dict(self.last_reasons)

    def _count(self, kind: str, reason: str) -> None:
        self.refusals[kind] = self.refusals.get(kind, 0) + 1
        self.last_reasons[kind] = reason

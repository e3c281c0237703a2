"""The operator lease: which console may command the robot.

One console holds the lease at a time. It takes it with a ``LeaseRequest`` ``acquire`` and keeps
it by sending anything at all: every accepted operator command, mode request, trajectory,
parameter change or ``renew`` counts as "heard from". A holder not heard from for ``timeout``
(1 s) loses the lease by itself, so a console that died, hung or lost its link frees the robot
for another console without anyone releasing it. ``release`` gives it back at once.

The controller refuses every command of a console that does not hold the lease, naming the
holder in the reason, except E-stop, which anyone may send (``ControllerService`` decides that;
this class only answers "may this console command now?").

Times are on the controller's monotonic clock [s]: a lease ages by when its holder's messages
arrived, never by their stamps, so a console's clock cannot keep a lease alive.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_TIMEOUT = 1.0  # a holder silent this long loses the lease [s]


@dataclass(frozen=True, slots=True)
class LeaseDecision:
    """The answer to a ``LeaseRequest``.

    Attributes:
        accepted: the request was granted.
        reason: why not, when refused; empty otherwise.
        holder: the console holding the lease afterwards; empty when nobody holds it.
    """

    accepted: bool
    reason: str
    holder: str


class Lease:
    """Thread-safe lease book-keeping (Zenoh callbacks and the status thread share it).

    Args:
        timeout: silence after which the holder loses the lease [s].
        clock: the controller's monotonic clock [s].
        on_change: called with a human-readable text whenever the holder changes (acquired,
            released, expired); it runs under the lease's lock, so it must only hand the text on.
    """

    def __init__(
        self,
        timeout: float = DEFAULT_TIMEOUT,
        clock: Callable[[], float] = time.monotonic,
        on_change: Callable[[str], None] | None = None,
    ) -> None:
        if not timeout > 0.0:
            raise ValueError(f"lease timeout = {timeout} s: allowed > 0")
        self.timeout = float(timeout)
        self._clock = clock
        self._on_change = on_change or (lambda text: None)
        self._lock = threading.Lock()
        self._holder = ""
        self._heard = 0.0  # when the holder was last heard from [s]

    def holder(self, now: float | None = None) -> str:
        """The console holding the lease now (after expiring a silent holder); "" for nobody."""
        with self._lock:
            self._expire(self._now(now))
            return self._holder

    def expire(self, now: float | None = None) -> None:
        """Expires a silent holder (the status thread calls this, so expiry is reported even
        when no console sends anything)."""
        with self._lock:
            self._expire(self._now(now))

    def use(self, console_id: str, now: float | None = None) -> str:
        """Whether ``console_id`` may command now; counts as hearing from it when it may.

        Returns:
            "" when ``console_id`` holds the lease (which is renewed), else the reason.
        """
        with self._lock:
            t = self._now(now)
            self._expire(t)
            if console_id and console_id == self._holder:
                self._heard = t
                return ""
            return self._refusal(console_id, t)

    def request(self, action: str, console_id: str, now: float | None = None) -> LeaseDecision:
        """Handles a ``LeaseRequest``: ``action`` acquire, renew or release.

        Acquire is granted when nobody holds the lease or ``console_id`` already does (a
        restarted console re-acquires its own lease). Renew and release need the lease.
        """
        with self._lock:
            t = self._now(now)
            self._expire(t)
            if not console_id:
                return LeaseDecision(
                    False, "console_id is empty: a console must name itself", self._holder
                )
            holds = console_id == self._holder
            if action == "acquire" and (holds or not self._holder):
                if not holds:
                    self._holder = console_id
                    self._on_change(f"lease acquired by console {console_id!r}")
                self._heard = t
                return LeaseDecision(True, "", self._holder)
            if action in ("renew", "release") and holds:
                if action == "release":
                    self._holder = ""
                    self._on_change(f"lease released by console {console_id!r}")
                else:
                    self._heard = t
                return LeaseDecision(True, "", self._holder)
            if action not in ("acquire", "renew", "release"):
                return LeaseDecision(
                    False,
                    f"lease action {action!r}: allowed acquire, renew, release",
                    self._holder,
                )
            return LeaseDecision(False, self._refusal(console_id, t), self._holder)

    # --- under the lock -----------------------------------------------------------------------

    def _now(self, now: float | None) -> float:
        return self._clock() if now is None else now

    def _expire(self, t: float) -> None:
        if self._holder and t - self._heard > self.timeout:
            self._on_change(
                f"lease of console {self._holder!r} expired: nothing heard for "
                f"{t - self._heard:.2f} s (timeout {self.timeout:.1f} s)"
            )
            self._holder = ""

    def _refusal(self, console_id: str, t: float) -> str:
        who = f"console {console_id!r}" if console_id else "a console without console_id"
        if not self._holder:
            return (
                f"{who} does not hold the lease: nobody holds it; acquire it first "
                "(LeaseRequest acquire)"
            )
        return (
            f"{who} does not hold the lease: held by console {self._holder!r} (heard from "
            f"{t - self._heard:.2f} s ago; it expires after {self.timeout:.1f} s of silence); "
            "only E-stop is accepted from other consoles"
        )

"""Who pressed a latched stop, and so who may reset it.

An E-stop is accepted from anyone, lease or not, so that nobody is ever kept from stopping the
robot. Its reset is the other way round: the robot moves again only when the one who stopped it
says so. Each stop is a ``Press``, kept until the stop is reset:

- an E-stop from a console is pressed by that console's own secret (``ModeRequest
  .console_secret``, random per console process, never shown to others);
- a stop that latches by itself (a force over the limit, a robot fault) is pressed in the name
  of the console that held the lease then (the secret it gave at acquire), since its operator was
  in control; with nobody holding it, or a console without a secret, in nobody's name.

Like the E-stop buttons of a machine, each press holds on its own: a console's reset withdraws
its own presses (it must hold the lease too), and the stop is reset once no press is left. A
press in nobody's name, or of a console that is gone, is withdrawn only on the controller's host
(``omnisurf reset --robot NAME``, ``transport.service.local_control``), which withdraws them all.
Whether a reset may then take effect (the cause no longer holds) is the service's decision.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from transport.service.lease import same_secret

MAX_PRESSES = 32  # presses kept apart; more are merged into one in nobody's name (bounded)
OVERFLOW = "more stops pressed than are kept apart"


@dataclass(frozen=True, slots=True)
class Press:
    """One stop that holds until reset.

    Attributes:
        cause: what stopped the robot, e.g. ``E-stop by console 'c2'``.
        secret: the secret that may withdraw it from a console; "" for nobody (only the
            controller's host).
        who: the display name of the console that may withdraw it; "" for nobody.
    """

    cause: str
    secret: str = ""
    who: str = ""

    def owner(self) -> str:
        """Who may reset it, in words."""
        return f"console {self.who!r}" if self.secret else "the controller's host only"


class StopLatch:
    """The presses of the latched stop (thread-safe: Zenoh callbacks, the loop thread and the
    local control socket share it)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._presses: list[Press] = []
        self._generation = 0  # changes with every press and withdrawal

    def press(self, cause: str, secret: str = "", who: str = "") -> None:
        """Adds a press (an E-stop or a fault that latched)."""
        with self._lock:
            self._add(Press(cause, secret, who if secret else ""))

    def press_if_clear(self, cause: str, secret: str = "", who: str = "") -> bool:
        """Adds a press unless one is there already (a fault seen on a tick, which a press of
        its own, e.g. an E-stop, may already explain); True when it did."""
        with self._lock:
            if self._presses:
                return False
            self._add(Press(cause, secret, who if secret else ""))
            return True

    def presses(self) -> tuple[Press, ...]:
        """The presses in force, oldest first."""
        with self._lock:
            return tuple(self._presses)

    def generation(self) -> int:
        """A number that changes whenever the presses do (a reset confirmed on the controller's
        host applies to the stop that was shown)."""
        with self._lock:
            return self._generation

    def latched(self) -> bool:
        """Whether any press holds."""
        with self._lock:
            return bool(self._presses)

    def split(self, secret: str) -> tuple[tuple[Press, ...], tuple[Press, ...]]:
        """(presses ``secret`` may withdraw, the others)."""
        with self._lock:
            mine = [secret != "" and same_secret(secret, p.secret) for p in self._presses]
            return (
                tuple(p for p, m in zip(self._presses, mine, strict=True) if m),
                tuple(p for p, m in zip(self._presses, mine, strict=True) if not m),
            )

    def withdraw(self, secret: str) -> int:
        """Withdraws the presses of ``secret``; returns how many."""
        with self._lock:
            keep = [p for p in self._presses if not (secret and same_secret(secret, p.secret))]
            n = len(self._presses) - len(keep)
            if n:
                self._presses = keep
                self._generation += 1
            return n

    def clear(self) -> None:
        """Withdraws every press (the stop is reset)."""
        with self._lock:
            if self._presses:
                self._presses = []
                self._generation += 1

    def _add(self, press: Press) -> None:
        """Under the lock. Bounded, as presses come from the network: a press already there is
        not repeated, and past ``MAX_PRESSES`` one press in nobody's name stands for the rest."""
        self._generation += 1
        if any(_same(press, p) for p in self._presses):
            return
        if len(self._presses) >= MAX_PRESSES:
            press = Press(OVERFLOW)
            if any(_same(press, p) for p in self._presses):
                return
        self._presses.append(press)


def _same(a: Press, b: Press) -> bool:
    """The same press (its secret compared in constant time: it came from the network)."""
    if (a.cause, a.who, bool(a.secret)) != (b.cause, b.who, bool(b.secret)):
        return False
    return not a.secret or same_secret(a.secret, b.secret)


DESCRIBED = 3  # presses named in a reason (a ModeReply stays far below its size limit)


def describe(presses: tuple[Press, ...]) -> str:
    """The presses in words: each cause and who may reset it (the first ``DESCRIBED``)."""
    words = "; ".join(f"{p.cause} (reset by {p.owner()})" for p in presses[:DESCRIBED])
    more = len(presses) - DESCRIBED
    return words + (f"; and {more} more" if more > 0 else "")

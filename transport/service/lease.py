"""The operator lease: which console may command the robot, as a capability.

A console's ``console_id`` is a name it gives itself, shown to everyone (``ControllerStatus``
carries the holder's), so it cannot be what grants authority: a second Zenoh session could use
the holder's name. Authority is a secret instead. ``acquire`` creates a lease with a random
128-bit token (``secrets.token_hex(16)``) that goes back only in the acquirer's ``LeaseReply``;
every command of the holder carries it (operator, mode but E-stop, trajectory, parameters, renew,
release) and is checked against it in constant time (``hmac.compare_digest``). A wrong or missing
token is refused with a reason that names the holder's display name, never a token.

Each lease also has a public id (random, broadcast in the status): a console tells from it
whether the controller still counts it as the holder, and the operator gate keys its order and
clock state by it, so sequence numbers belong to a lease and start over at each acquire.

The holder keeps the lease by being heard from: every accepted command counts. A holder not heard
from for ``timeout`` (1 s) loses it by itself, so a console that died, hung or lost its link frees
the robot. A console restarted while it held the lease has lost its token with its process: like
anyone else it waits for that second of silence, then acquires a new lease. ``release`` gives it
back at once.

At acquire a console may give its own secret (``console_secret``); a stop that latches while it
holds the lease (a fault) names that secret as the one that may reset it
(``transport.service.stop_latch``).

Times are on the controller's monotonic clock [s]: a lease ages by when its holder's messages
arrived, never by their stamps, so a console's clock cannot keep a lease alive.
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_TIMEOUT = 1.0  # a holder silent this long loses the lease [s]
TOKEN_BYTES = 16  # a lease token: 128 random bits (32 hex characters)
LEASE_ID_BYTES = 8  # a lease's public id: 64 random bits (16 hex characters)


@dataclass(frozen=True, slots=True)
class LeaseDecision:
    """The answer to a ``LeaseRequest``.

    Attributes:
        accepted: the request was granted.
        reason: why not, when refused; empty otherwise. Never holds a token.
        holder: the display name of the console holding the lease afterwards; "" for nobody.
        lease_id: the public id of the lease in force afterwards; "" for none.
        token: the lease's secret, only in the answer to an accepted acquire; "" otherwise.
    """

    accepted: bool
    reason: str
    holder: str
    lease_id: str = ""
    token: str = ""


def same_secret(given: str, kept: str) -> bool:
    """``given`` equals the non-empty secret ``kept``, compared in constant time."""
    return bool(kept) and hmac.compare_digest(given.encode("utf-8"), kept.encode("utf-8"))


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
        self._holder = ""  # display name of the holder
        self._token = ""  # the lease's secret; "" while nobody holds it
        self._id = ""  # the lease's public id
        self._console_secret = ""  # the holder's own secret, given at acquire
        self._heard = 0.0  # when the holder was last heard from [s]

    # --- what anyone may know -----------------------------------------------------------------

    def holder(self, now: float | None = None) -> str:
        """The holder's display name now (after expiring a silent holder); "" for nobody."""
        return self.public(now)[0]

    def lease_id(self, now: float | None = None) -> str:
        """The public id of the lease in force now; "" for none."""
        return self.public(now)[1]

    def public(self, now: float | None = None) -> tuple[str, str]:
        """(holder's display name, lease id) now, read together; ("", "") for nobody."""
        with self._lock:
            self._expire(self._now(now))
            return self._holder, self._id

    def holder_secret(self, now: float | None = None) -> str:
        """The console secret the holder gave at acquire ("" for none, or nobody holds it)."""
        with self._lock:
            self._expire(self._now(now))
            return self._console_secret

    def expire(self, now: float | None = None) -> None:
        """Expires a silent holder (the status thread calls this, so expiry is reported even
        when no console sends anything)."""
        with self._lock:
            self._expire(self._now(now))

    # --- what the token allows ----------------------------------------------------------------

    def holds(self, token: str, now: float | None = None) -> bool:
        """Whether ``token`` is the token of the lease in force (without renewing it)."""
        with self._lock:
            self._expire(self._now(now))
            return bool(self._token) and same_secret(token, self._token)

    def use(self, token: str, console_id: str = "", now: float | None = None) -> str:
        """Whether a command carrying ``token`` may act now; counts as hearing from the holder
        when it may.

        Args:
            token: the command's ``lease_token``.
            console_id: the command's display name (only to name the sender in a refusal).
            now: controller clock [s]; None: now.

        Returns:
            "" when ``token`` is the lease's (which is renewed), else the reason.
        """
        return self.check(token, console_id, now)[0]

    def check(self, token: str, console_id: str = "", now: float | None = None) -> tuple[str, str]:
        """``use``, also returning the id of the lease the command acts under (read in the same
        step, so a command is never counted under a lease taken after its check).

        Returns:
            ("", lease id) when ``token`` is the lease's (renewed), else (reason, "").
        """
        with self._lock:
            t = self._now(now)
            self._expire(t)
            if self._token and same_secret(token, self._token):
                self._heard = t
                return "", self._id
            return self._refusal(console_id, token, t), ""

    def request(
        self,
        action: str,
        console_id: str,
        token: str = "",
        console_secret: str = "",
        now: float | None = None,
    ) -> LeaseDecision:
        """Handles a ``LeaseRequest``: ``action`` acquire, renew or release.

        Acquire is granted when nobody holds the lease (a new lease, a new token) or ``token``
        is already the lease's (the holder keeps its lease and token). Renew and release need
        the token.

        Args:
            action: acquire, renew or release.
            console_id: the requester's display name (non-empty).
            token: the requester's ``lease_token``.
            console_secret: acquire: the requester's own secret (kept while it holds the lease).
            now: controller clock [s]; None: now.
        """
        with self._lock:
            t = self._now(now)
            self._expire(t)
            if not console_id:
                return self._decision(False, "console_id is empty: a console must name itself")
            if action not in ("acquire", "renew", "release"):
                return self._decision(
                    False, f"lease action {action!r}: allowed acquire, renew, release"
                )
            holds = bool(self._token) and same_secret(token, self._token)
            if action == "acquire" and (holds or not self._token):
                if not holds:
                    self._token = secrets.token_hex(TOKEN_BYTES)
                    self._id = secrets.token_hex(LEASE_ID_BYTES)
                    self._holder = console_id
                    self._on_change(f"lease acquired by console {console_id!r}")
                self._console_secret = console_secret or self._console_secret
                self._heard = t
                return self._decision(True, "", token=self._token)
            if action in ("renew", "release") and holds:
                if action == "release":
                    self._on_change(f"lease released by console {self._holder!r}")
                    self._clear()
                else:
                    self._heard = t
                return self._decision(True, "")
            return self._decision(False, self._refusal(console_id, token, t))

    # --- under the lock -----------------------------------------------------------------------

    def _decision(self, accepted: bool, reason: str, token: str = "") -> LeaseDecision:
        return LeaseDecision(accepted, reason, self._holder, self._id, token)

    def _now(self, now: float | None) -> float:
        return self._clock() if now is None else now

    def _clear(self) -> None:
        self._holder = self._token = self._id = self._console_secret = ""

    def _expire(self, t: float) -> None:
        if self._token and t - self._heard > self.timeout:
            self._on_change(
                f"lease of console {self._holder!r} expired: nothing heard for "
                f"{t - self._heard:.2f} s (timeout {self.timeout:.1f} s)"
            )
            self._clear()

    def _refusal(self, console_id: str, token: str, t: float) -> str:
        who = f"console {console_id!r}" if console_id else "a console without console_id"
        if not token:
            why = "its command carries no lease_token (the token its acquire returned)"
        else:
            why = "its lease_token is not the token of the lease in force"
        if not self._token:
            return (
                f"{who} does not hold the lease: {why}; nobody holds it: acquire it first "
                "(LeaseRequest acquire)"
            )
        return (
            f"{who} does not hold the lease: {why}; held by console {self._holder!r} (heard "
            f"from {t - self._heard:.2f} s ago; it expires after {self.timeout:.1f} s of "
            "silence); only E-stop is accepted from other consoles"
        )

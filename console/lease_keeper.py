"""The console's half of the operator lease: the token it holds and the secret it is.

The lease is a capability (docs/protocol.md, "The lease"): ``console_id`` is only the name the
controller shows, while the token an accepted ``acquire`` returns is what the controller obeys,
so it goes on every command (operator, mode, trajectory, parameters, renew, release). The keeper
holds it with the lease's public id, and ``holding`` is true only while the controller agrees: it
ends when a lease query carrying the token is refused, or when a status stamped after the grant
shows another lease or none (a status stamped before it may still show the old state). A console
restarted while it held the lease starts with a new keeper and no token: it waits, like anyone,
for the old lease to expire after 1 s of silence.

The keeper also draws the console's own random ``secret`` once. It goes with every E-stop (the
controller remembers this console as the presser), with ``reset`` (only the presser may reset its
stop) and with ``acquire`` (a fault that latches while this console holds the lease is its to
reset). It is never shown, and never sent with anything else.
"""

from __future__ import annotations

import secrets
import threading
from typing import Any

from transport.wire.geometry import seconds

SECRET_BYTES = 16  # the console's secret: 128 random bits (32 hex characters)
SECRET_REQUESTS = ("estop", "reset")  # the mode requests that carry the console's secret


class LeaseKeeper:
    """A console's lease token, its lease's public id and its own secret (thread-safe: Zenoh
    threads deliver replies and statuses while the GUI sends)."""

    def __init__(self) -> None:
        self.secret = secrets.token_hex(SECRET_BYTES)
        self._lock = threading.Lock()
        self._token = ""
        self._id = ""
        self._granted_at = 0.0  # the controller's clock when it answered the grant [s]

    @property
    def token(self) -> str:
        """The token to put on a command; "" when this console holds no lease."""
        return self._token

    @property
    def lease_id(self) -> str:
        """The public id of the lease held; "" when none."""
        return self._id

    @property
    def holding(self) -> bool:
        """This console holds a lease the controller still counts as in force."""
        return bool(self._token)

    def on_reply(self, action: str, carried: str, accepted: bool, reply: Any) -> None:
        """A ``LeaseReply`` to ``action`` whose request carried the token ``carried``."""
        with self._lock:
            if accepted and action == "acquire" and reply.lease_token:
                self._token, self._id = reply.lease_token, reply.lease_id
                self._granted_at = seconds(reply.stamp)
            elif (not accepted or action == "release") and self._token == carried:
                self._drop()  # the controller does not count this token (any more)

    def on_status(self, status: Any) -> str:
        """A ``ControllerStatus``; returns why the lease was lost when it shows that, else ""."""
        with self._lock:
            if not (
                self._token
                and status.lease_id != self._id
                and seconds(status.header.stamp) > self._granted_at
            ):
                return ""
            self._drop()
        holder = f"console {status.lease_holder!r}" if status.lease_id else "nobody"
        return f"lease lost: the controller shows {holder} holding it"

    def _drop(self) -> None:
        self._token = self._id = ""
        self._granted_at = 0.0

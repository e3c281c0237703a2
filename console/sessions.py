"""The console's browser sessions: what a page opened with the right ``?token=`` gets instead of
the credential.

A session id is random (``secrets.token_urlsafe(32)``, 256 bits) and lives ``lifetime``
(12 h) from its issue: the browser is told the same (the cookie's ``Max-Age``) and the server
forgets it then too, whatever the browser does. The store keeps a digest of each id, never the id,
and at most ``max_sessions`` of them (the oldest goes first). Sessions live in the console's
memory only: a restarted console knows none, and the browser opens ``?token=`` again.

Times are given by the caller (``now``: monotonic [s]).
"""

from __future__ import annotations

import hashlib
import secrets
import threading
from collections import OrderedDict

LIFETIME = 12 * 3600.0  # a session's life [s]
MAX_SESSIONS = 256
ID_BYTES = 32  # a session id's randomness [bytes]


def _key(session_id: str) -> bytes:
    return hashlib.sha256(session_id.encode()).digest()


class SessionStore:
    """The live sessions and their expiry; thread-safe.

    Args:
        lifetime: a session's life from its issue [s].
        max_sessions: the most sessions kept.
    """

    def __init__(self, lifetime: float = LIFETIME, max_sessions: int = MAX_SESSIONS) -> None:
        self.lifetime = lifetime
        self.max_sessions = max_sessions
        self._expiry: OrderedDict[bytes, float] = OrderedDict()  # digest -> expiry [s]
        self._lock = threading.Lock()

    def issue(self, now: float) -> str:
        """A new session id, valid until ``now + lifetime``."""
        session_id = secrets.token_urlsafe(ID_BYTES)
        with self._lock:
            self._drop_expired(now)
            while len(self._expiry) >= self.max_sessions:
                self._expiry.popitem(last=False)
            self._expiry[_key(session_id)] = now + self.lifetime
        return session_id

    def remaining(self, session_id: str, now: float) -> float:
        """How long the session has left [s]; 0.0 for an unknown or expired one."""
        with self._lock:
            expiry = self._expiry.get(_key(session_id))
            if expiry is None:
                return 0.0
            if expiry <= now:
                del self._expiry[_key(session_id)]
                return 0.0
            return expiry - now

    def __len__(self) -> int:
        return len(self._expiry)

    def _drop_expired(self, now: float) -> None:
        # Issued in order with one lifetime: the oldest expire first.
        while self._expiry and next(iter(self._expiry.values())) <= now:
            self._expiry.popitem(last=False)

"""Per-address backoff of failed console handshakes: a sliding window of the wrong credentials
each remote address presented.

Each failure is kept with its time and a digest of the value presented. While an address has
``limit`` (20) failures within the last ``window`` (60 s), every handshake from it is refused
with HTTP 429, the right credential too, until the oldest of them leaves the window: at most
``limit`` guesses per rolling window. A wrong value the address already presented within the
window counts once: a tab left open with a stale cookie, retrying every second, guesses nothing
new and does not lock out its own address. A handshake that presents no credential at all
guesses nothing and is not counted.

An address is an IPv4 address, or the /64 network of an IPv6 one (one host usually holds a whole
/64). Memory is bounded: at most ``max_addresses`` addresses with at most ``limit`` entries each;
when a new address finds the table full, addresses whose failures all left the window go
first, then the one whose last failure is the oldest.

Times are given by the caller (``now``: monotonic [s]), so the window is tested without a clock.
"""

from __future__ import annotations

import hashlib
import ipaddress
import logging
import threading
from collections import OrderedDict, deque

log = logging.getLogger(__name__)

LIMIT = 20  # failures within the window after which an address is refused
WINDOW = 60.0  # [s]
MAX_ADDRESSES = 4096
IPV6_PREFIX = 64  # an IPv6 address counts as its /64 network


def address_key(address: str) -> str:
    """The key an address's failures are counted under: the IPv4 address (also one mapped into
    IPv6), the /64 network of an IPv6 one, the text itself for anything else."""
    try:
        ip = ipaddress.ip_address(address.split("%", 1)[0])
    except ValueError:
        return address
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return str(ip.ipv4_mapped)
        return str(ipaddress.IPv6Network((ip, IPV6_PREFIX), strict=False))
    return str(ip)


def digest(value: str) -> bytes:
    """What is kept of a presented value: a short hash, never the value."""
    return hashlib.sha256(value.encode()).digest()[:16]


class FailureBackoff:
    """The failures of the recent window, per address; thread-safe.

    Args:
        limit: failures within ``window`` after which an address is refused.
        window: the sliding window [s].
        max_addresses: the most addresses kept.
    """

    def __init__(
        self, limit: int = LIMIT, window: float = WINDOW, max_addresses: int = MAX_ADDRESSES
    ) -> None:
        self.limit = limit
        self.window = window
        self.max_addresses = max_addresses
        self._failures: OrderedDict[str, deque[tuple[float, bytes]]] = OrderedDict()
        self._lock = threading.Lock()

    def retry_after(self, address: str, now: float) -> float:
        """How long ``address`` stays refused [s]; 0.0 when it may try."""
        with self._lock:
            entries = self._current(address_key(address), now)
            if entries is None or len(entries) < self.limit:
                return 0.0
            return entries[-self.limit][0] + self.window - now

    def fail(self, address: str, value: str, now: float) -> int:
        """Counts a failed handshake of ``address`` that presented ``value``; returns the failures
        now counted in its window."""
        key, seen = address_key(address), digest(value)
        with self._lock:
            entries = self._current(key, now)
            if entries is None:
                self._make_room(now)
                entries = self._failures[key] = deque(maxlen=self.limit)
            if all(d != seen for _, d in entries):
                entries.append((now, seen))
            self._failures.move_to_end(key)
            return len(entries)

    def addresses(self) -> int:
        """How many addresses the table holds."""
        return len(self._failures)

    def _current(self, key: str, now: float) -> deque[tuple[float, bytes]] | None:
        entries = self._failures.get(key)
        if entries is None:
            return None
        while entries and entries[0][0] <= now - self.window:
            entries.popleft()
        if not entries:
            del self._failures[key]
            return None
        return entries

    def _make_room(self, now: float) -> None:
        if len(self._failures) < self.max_addresses:
            return
        for key in [k for k, e in self._failures.items() if e[-1][0] <= now - self.window]:
            del self._failures[key]
        while len(self._failures) >= self.max_addresses:
            key, _ = self._failures.popitem(last=False)
            log.warning("console backoff: table full, forgot the failures of %s", key)

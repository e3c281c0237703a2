"""The transport package's exceptions: one base, ``TransportError``.

Every message names what was wrong and what is allowed.
"""

from __future__ import annotations


class TransportError(Exception):
    """Base of every error raised by ``transport``."""


class CodecError(TransportError, ValueError):
    """A message could not be encoded or decoded, or its content is out of range."""


class KeyExprError(TransportError, ValueError):
    """A robot name, console id or ROS topic cannot form a valid key expression."""


class SessionError(TransportError):
    """A Zenoh session could not be opened (bad endpoint, address in use, router unreachable)."""

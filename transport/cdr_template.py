"""CDR bytes of a message whose strings and sequence lengths never change, refilled with new
numbers without building a message: the per-tick topics of the service recording.

A controller service recording writes five messages per control tick (joint states, wrench,
odometry, both commands). Built and encoded through ``transport.codec`` they cost ~55 µs per
tick of Python holding the GIL, measured ~10 % of a core at 500 Hz, which the loop thread and
the command callbacks then wait for. Their layout is fixed for a session (the joint names and
frame ids do not change), so ``CdrTemplate`` encodes one probe message through ``codec`` once,
finds where its stamp and numbers landed, and afterwards only writes new values into a copy of
those bytes. The bytes are exactly ``codec.encode``'s (tests/transport/test_cdr_template.py
checks it); ``codec`` stays the one place that defines every encoding.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np

from transport import codec
from transport.errors import CodecError
from transport.geometry import to_time

# Probe stamp and numbers: distinct bit patterns, each expected exactly once in the bytes.
_PROBE_STAMP = 1234567.891234567
_PROBE_BASE = 7919.0


class CdrTemplate:
    """The bytes of ``build(stamp, values)`` for any stamp [s] and ``n`` float values.

    Args:
        build: makes the message from a stamp [s] and an (n,) array; every value must land in
            the bytes as one little-endian float64 (no unit change, no derived value).
        n: how many values.
        stamped: the message has a stamp (a header); False: ``stamp`` is ignored.

    Raises:
        CodecError: a probe value or the stamp is not found exactly once (the message derives
            its fields from the values, or its layout is not fixed).
    """

    def __init__(
        self, build: Callable[[float, np.ndarray], object], n: int, stamped: bool = True
    ) -> None:
        probe = _PROBE_BASE + np.arange(n) * 1.0009765625 + 0.5 ** np.arange(1, n + 1)
        data = bytes(codec.encode(build(_PROBE_STAMP, probe)))
        t = to_time(_PROBE_STAMP)
        self._stamped = stamped
        self._sec = _find(data, struct.pack("<i", t.sec), "stamp sec") if stamped else 0
        self._nanosec = _find(data, struct.pack("<I", t.nanosec), "stamp nanosec") if stamped else 0
        self._offsets = [
            _find(data, struct.pack("<d", v), f"value {i}") for i, v in enumerate(probe)
        ]
        self._template = data
        self.n = n

    def encode(self, stamp: float, values: Sequence[float] | np.ndarray) -> bytes:
        """The CDR bytes, as ``codec.encode(build(stamp, values))`` gives them."""
        buf = bytearray(self._template)
        pack = struct.pack_into
        if self._stamped:
            t = to_time(stamp)
            pack("<i", buf, self._sec, t.sec)
            pack("<I", buf, self._nanosec, t.nanosec)
        for offset, value in zip(self._offsets, values, strict=True):
            pack("<d", buf, offset, value)
        return bytes(buf)


def _find(data: bytes, needle: bytes, what: str) -> int:
    at = data.find(needle)
    if at < 0 or data.find(needle, at + 1) >= 0:
        raise CodecError(f"CDR template: {what} found {data.count(needle)} times, allowed once")
    return at

"""CDR bytes of a message whose strings and sequence lengths never change, refilled with new
numbers without building a message: the per-tick topics of the service recording.

A controller service recording writes five messages per control tick (joint states, wrench,
odometry, both commands). Built and encoded through ``transport.wire.codec`` they cost a
sizeable fraction of the loop's own tick time in Python holding the GIL, which the loop thread
and the command callbacks then wait for (docs/performance.md gives the figures). Their layout is
fixed for a session (the joint names and frame ids do not change), so ``CdrTemplate`` encodes one
probe message through ``codec`` once, finds where its stamp and numbers landed, and afterwards
only writes new values into a copy of those bytes. The bytes are exactly ``codec.encode``'s
(tests/transport/wire/test_cdr_template.py checks it); ``codec`` stays the one place that defines
every encoding.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np

from transport.wire import codec
from transport.wire.errors import CodecError
from transport.wire.geometry import to_time

# Probe stamp and numbers: distinct bit patterns, each expected exactly once in the bytes.
_PROBE_STAMP = 1234567.891234567
_PROBE_BASE = 7919.0
_INT_DTYPES = {"<Q": "<u8", "<q": "<i8", "<I": "<u4", "<i": "<i4"}


class CdrTemplate:
    """The bytes of ``build(stamp, values)`` for any stamp [s] and ``n`` float values.

    Args:
        build: makes the message from a stamp [s] and an (n,) array (and, with ``ints``, a
            tuple of integers); every value must land in the bytes as one little-endian float64
            (every integer as its format), no unit change, no derived value.
        n: how many values.
        stamped: the message has a stamp (a header); False: ``stamp`` is ignored.
        ints: struct formats of integer fields (``<Q`` uint64, ``<i`` int32, ...), passed to
            ``build`` as its third argument.

    Raises:
        CodecError: a probe value or the stamp is not found exactly once (the message derives
            its fields from the values, or its layout is not fixed).
    """

    def __init__(
        self,
        build: Callable[..., object],
        n: int,
        stamped: bool = True,
        ints: Sequence[str] = (),
    ) -> None:
        probe = _PROBE_BASE + np.arange(n) * 1.0009765625 + 0.5 ** np.arange(1, n + 1)
        int_probe = tuple(_int_probe(fmt, j) for j, fmt in enumerate(ints))
        msg = build(_PROBE_STAMP, probe, int_probe) if ints else build(_PROBE_STAMP, probe)
        data = bytes(codec.encode(msg))
        t = to_time(_PROBE_STAMP)
        self._stamped = stamped
        self._sec = _find(data, struct.pack("<i", t.sec), "stamp sec") if stamped else 0
        self._nanosec = _find(data, struct.pack("<I", t.nanosec), "stamp nanosec") if stamped else 0
        self._offsets = [
            _find(data, struct.pack("<d", v), f"value {i}") for i, v in enumerate(probe)
        ]
        self._ints = [
            (fmt, _find(data, struct.pack(fmt, v), f"integer {j}"))
            for j, (fmt, v) in enumerate(zip(ints, int_probe, strict=True))
        ]
        self._template = data
        self.n = n

    def encode_many(
        self,
        stamps: np.ndarray,
        values: np.ndarray,
        ints: np.ndarray | None = None,
    ) -> list[bytes]:
        """The bytes of N messages at once: ``stamps`` (N,) [s], ``values`` (N, n), ``ints``
        (N, len(ints)); each item equals ``encode`` of its row.

        Raises:
            CodecError: a stamp is not finite or outside int32 seconds.
        """
        stamps = np.asarray(stamps, dtype=np.float64).reshape(-1)
        N, L = stamps.size, len(self._template)
        values = np.asarray(values, dtype="<f8").reshape(N, self.n)
        buf = np.empty((N, L), dtype=np.uint8)
        buf[:] = np.frombuffer(self._template, dtype=np.uint8)
        if self._stamped and N:
            if not (np.isfinite(stamps).all() and (np.abs(stamps) < 2.0**31 - 1).all()):
                raise CodecError("stamp: allowed a finite time within ±2^31 s")
            sec, nanosec = np.divmod(np.rint(stamps * 1e9).astype(np.int64), 1_000_000_000)
            buf[:, self._sec : self._sec + 4] = _bytes_of(sec.astype("<i4"), 4)
            buf[:, self._nanosec : self._nanosec + 4] = _bytes_of(nanosec.astype("<u4"), 4)
        for j, at in enumerate(self._offsets):
            buf[:, at : at + 8] = _bytes_of(values[:, j], 8)
        if self._ints:
            assert ints is not None
            ints = np.asarray(ints).reshape(N, len(self._ints))
            for j, (fmt, at) in enumerate(self._ints):
                dtype = np.dtype(_INT_DTYPES[fmt])
                buf[:, at : at + dtype.itemsize] = _bytes_of(
                    ints[:, j].astype(dtype), dtype.itemsize
                )
        data = buf.tobytes()
        return [data[i * L : (i + 1) * L] for i in range(N)]

    def encode(
        self, stamp: float, values: Sequence[float] | np.ndarray, ints: Sequence[int] = ()
    ) -> bytes:
        """The CDR bytes, as ``codec.encode(build(stamp, values[, ints]))`` gives them."""
        buf = bytearray(self._template)
        pack = struct.pack_into
        if self._stamped:
            t = to_time(stamp)
            pack("<i", buf, self._sec, t.sec)
            pack("<I", buf, self._nanosec, t.nanosec)
        for offset, value in zip(self._offsets, values, strict=True):
            pack("<d", buf, offset, value)
        for (fmt, offset), value in zip(self._ints, ints, strict=True):
            pack(fmt, buf, offset, value)
        return bytes(buf)


def _int_probe(fmt: str, j: int) -> int:
    """A distinctive integer for ``fmt``: bytes unlikely to occur elsewhere in a message."""
    if fmt not in _INT_DTYPES:
        raise ValueError(f"integer format {fmt!r}: allowed {', '.join(_INT_DTYPES)}")
    size = struct.calcsize(fmt)
    return (0x3A5B7C00 + 17 * j) if size == 4 else (0x1F2E3D4C5B6A0000 + 17 * j)


def _bytes_of(column: np.ndarray, size: int) -> np.ndarray:
    """A column of little-endian numbers as (N, size) bytes."""
    return np.ascontiguousarray(column).view(np.uint8).reshape(-1, size)


def _find(data: bytes, needle: bytes, what: str) -> int:
    at = data.find(needle)
    if at < 0 or data.find(needle, at + 1) >= 0:
        raise CodecError(f"CDR template: {what} found {data.count(needle)} times, allowed once")
    return at

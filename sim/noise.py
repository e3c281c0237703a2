"""Standard normal draws in blocks: a 500 Hz simulation draws a few numbers per tick, and each
``Generator.normal`` call costs microseconds. The stream stays deterministic for its seed."""

from __future__ import annotations

import numpy as np


class NormalStream:
    """Hands out N(0, 1) samples from pre-drawn blocks of a Generator."""

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self.rng = rng
        self.block = block
        self._buffer = rng.standard_normal(block)
        self._floats: list[float] | None = None  # the block as plain floats, made when asked
        self._next = 0

    def take(self, n: int) -> np.ndarray:
        """The next n samples, (n,)."""
        if self._next + n > self.block:
            self._refill()
        out = self._buffer[self._next : self._next + n]
        self._next += n
        return out

    def floats(self, n: int) -> list[float]:
        """The next n samples as plain floats: ``take(n).tolist()``, the same numbers, without
        an array per call (the per-tick models draw a few at a time)."""
        if self._next + n > self.block:
            self._refill()
        floats = self._floats
        if floats is None:
            floats = self._floats = self._buffer.tolist()
        out = floats[self._next : self._next + n]
        self._next += n
        return out

    def _refill(self) -> None:
        self._buffer = self.rng.standard_normal(self.block)
        self._floats = None
        self._next = 0

    def one(self) -> float:
        return float(self.take(1)[0])

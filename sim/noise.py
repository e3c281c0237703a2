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
        self._next = 0

    def take(self, n: int) -> np.ndarray:
        """The next n samples, (n,)."""
        if self._next + n > self.block:
            self._buffer = self.rng.standard_normal(self.block)
            self._next = 0
        out = self._buffer[self._next : self._next + n]
        self._next += n
        return out

    def one(self) -> float:
        return float(self.take(1)[0])

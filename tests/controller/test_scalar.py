from __future__ import annotations

import math
import struct

import numpy as np

from controller.scalar import clamp


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_clamp_is_min_max_to_the_bit_nan_signed_zero_and_crossed_bounds_included():
    rng = np.random.default_rng(0)
    special = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 1e-300, -1e-300]
    values = special + rng.normal(0.0, 2.0, 300).tolist()
    for x in values:
        for lo in special[:6] + rng.normal(0.0, 1.0, 6).tolist():
            for hi in special[:6] + rng.normal(0.0, 1.0, 6).tolist():
                expected = min(max(x, lo), hi)
                assert _bits(clamp(x, lo, hi)) == _bits(expected), (x, lo, hi)

"""Scalar helpers for the per-tick code, which runs on plain floats."""

from __future__ import annotations


def clamp(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)``, the same value in every case (NaN in, NaN out), at a fraction
    of the cost: each builtin ``min``/``max`` call costs ~90 ns, a comparison ~10 ns."""
    y = lo if lo > x else x
    return hi if hi < y else y

"""Scalar helpers for the per-tick code, which runs on plain floats."""

from __future__ import annotations


def clamp(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)``, the same value in every case (NaN in, NaN out), with two
    comparisons instead of two builtin calls, whose call overhead dominates on plain floats."""
    y = lo if lo > x else x
    return hi if hi < y else y

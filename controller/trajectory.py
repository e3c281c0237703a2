"""Tangent-plane trajectories: the sample type, the protocol every pattern implements, and the
parameter checks the patterns share.

A trajectory lives in the 2-D tangent-plane frame of the surface patch being worked; its origin is
the trajectory's start point. The controller samples it at its own rate (500 Hz) with the time
since the start and lifts the result onto the surface.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from controller.errors import ParameterError


@dataclass(frozen=True, slots=True)
class TrajectorySample:
    """One sample of a trajectory.

    Every call of ``Trajectory.sample`` returns fresh arrays, so a caller may keep or modify them.

    Attributes:
        position: point on the path in the tangent-plane frame, origin at the start [m]; shape (2,).
        velocity: velocity along the path [m/s]; shape (2,); zero once ``done``.
        progress: fraction of the path length travelled, in [0, 1] [-].
        done: True once the end of the path has been reached (t >= duration).
    """

    position: np.ndarray  # (2,) [m]
    velocity: np.ndarray  # (2,) [m/s]
    progress: float
    done: bool


@runtime_checkable
class Trajectory(Protocol):
    """A planar path travelled at a known speed, sampled by time since its start.

    ``length`` and ``duration`` are read-only; a plain attribute or a property satisfies them.
    """

    @property
    def length(self) -> float:
        """Path length [m]."""
        ...

    @property
    def duration(self) -> float:
        """Time to travel the whole path [s]."""
        ...

    def sample(self, t: float) -> TrajectorySample:
        """Samples the trajectory.

        Args:
            t: time since the start [s]; for t >= duration the end point is returned with zero
                velocity, progress 1.0 and done True.

        Returns:
            The sample at time ``t``.

        Raises:
            ValueError: if ``t`` is negative or NaN.
        """
        ...

    def patch_polygon(self) -> np.ndarray:
        """Outline of the area the path is meant to cover, for coverage metrics.

        Returns:
            Vertices [m] in the tangent-plane frame, counter-clockwise; shape (K, 2).
        """
        ...

    def path(self, n: int) -> np.ndarray:
        """Points along the path, evenly spaced in arc length, first = start, last = end.

        Args:
            n: number of points, >= 2.

        Returns:
            Points [m] in the tangent-plane frame; shape (n, 2).
        """
        ...


def check_time(t: float) -> None:
    """Refuses a sampling time that is negative or NaN.

    Args:
        t: time since the start [s].

    Raises:
        ValueError: if ``t`` is negative or NaN.
    """
    if not t >= 0.0:
        raise ValueError(f"trajectory time t = {t!r} s is not allowed: must be >= 0")


def check_point_count(n: int) -> None:
    """Refuses a point count for ``Trajectory.path`` that is not an integer >= 2.

    Args:
        n: number of points [-].

    Raises:
        ValueError: if ``n`` is not an integer >= 2.
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
        raise ValueError(f"path point count n = {n!r} is not allowed: must be an integer >= 2")


def _fmt(x: float) -> str:
    return f"{x:g}"


def require_real(
    owner: str,
    name: str,
    value: object,
    unit: str,
    low: float,
    high: float,
    *,
    low_open: bool = True,
) -> float:
    """Checks a real parameter against its allowed range.

    Args:
        owner: name of the parameter set, e.g. ``"raster"``.
        name: name of the field, e.g. ``"speed"``.
        value: the value given.
        unit: unit shown in the message, e.g. ``"m/s"``; empty for dimensionless values.
        low: lower bound of the range.
        high: upper bound of the range (always included).
        low_open: whether ``low`` itself is excluded.

    Returns:
        ``value`` as a Python float.

    Raises:
        ParameterError: if ``value`` is not a finite real number within the range; the message
            names the field, the value and the range.
    """
    interval = f"{'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}]"
    suffix = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(
            f"{owner}.{name} = {value!r} is not allowed: "
            f"must be a real number in {interval}{suffix}"
        )
    x = float(value)
    above_low = x > low if low_open else x >= low
    if not (math.isfinite(x) and above_low and x <= high):
        raise ParameterError(
            f"{owner}.{name} = {x!r}{suffix} is not allowed: must be in {interval}"
        )
    return x


def require_int(owner: str, name: str, value: object, low: int, high: int) -> int:
    """Checks an integer parameter against its allowed range (both ends included).

    Args:
        owner: name of the parameter set, e.g. ``"raster"``.
        name: name of the field, e.g. ``"passes"``.
        value: the value given.
        low: smallest allowed value.
        high: largest allowed value.

    Returns:
        ``value`` as a Python int.

    Raises:
        ParameterError: if ``value`` is not an integer within the range.
    """
    shown: object = value
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        n = int(value)
        if low <= n <= high:
            return n
        shown = n
    raise ParameterError(
        f"{owner}.{name} = {shown!r} is not allowed: must be an integer in [{low}, {high}]"
    )


def require_choice(owner: str, name: str, value: object, choices: tuple[str, ...]) -> str:
    """Checks a parameter that must be one of a few strings.

    Args:
        owner: name of the parameter set, e.g. ``"spiral"``.
        name: name of the field, e.g. ``"direction"``.
        value: the value given.
        choices: the allowed values.

    Returns:
        ``value``.

    Raises:
        ParameterError: if ``value`` is not one of ``choices``.
    """
    if not isinstance(value, str) or value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{owner}.{name} = {value!r} is not allowed: must be one of {allowed}")
    return value

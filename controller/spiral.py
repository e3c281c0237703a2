"""Archimedean spiral trajectory: from the centre (the start point) out to a given radius.

The spiral is r = b * theta with b = pitch / (2 pi), so neighbouring turns are ``pitch`` apart. It
is travelled at constant speed along the arc: the arc length from the centre is

    s(theta) = (b / 2) * (theta * sqrt(1 + theta**2) + asinh(theta)),

and each sample inverts s -> theta with a precomputed table (theta at evenly spaced sqrt(s))
refined by Newton steps on s(theta) to machine precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.trajectory import (
    TrajectorySample,
    check_point_count,
    check_time,
    require_choice,
    require_real,
)

_TABLE_CELLS = 4096  # cells of the sqrt(arc length) -> angle table [-]
_NEWTON_MAX = 8  # Newton steps allowed per inversion [-]; 2-3 are taken away from the centre
_NEWTON_RTOL = 1e-15  # stop when the angle step is below this fraction of the angle [-]
_PATCH_VERTICES = 256  # vertices of the polygon approximating the covered disc [-]


def _arc_length(theta: float, b: float) -> float:
    """Arc length of the spiral r = b * theta from the centre to ``theta`` [m]."""
    return 0.5 * b * (theta * math.sqrt(1.0 + theta * theta) + math.asinh(theta))


def _arc_length_v(theta: np.ndarray, b: float) -> np.ndarray:
    """Vectorised ``_arc_length``: (N,) [rad] -> (N,) [m]."""
    return 0.5 * b * (theta * np.sqrt(1.0 + theta * theta) + np.arcsinh(theta))


@dataclass(frozen=True)
class SpiralParams:
    """Parameters of an Archimedean spiral.

    Attributes:
        pitch: radial distance between neighbouring turns [m], in (0, 0.5].
        outer_radius: radius at which the spiral ends [m], in (0, 2].
        speed: tangential speed [m/s], in (0, 0.5].
        direction: sense of rotation seen from +z of the tangent plane, "ccw" or "cw".

    Raises:
        ParameterError: if a field is out of its range; the message names the field, the value
            and the range.
    """

    pitch: float
    outer_radius: float
    speed: float
    direction: str = "ccw"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "pitch", require_real("spiral", "pitch", self.pitch, "m", 0.0, 0.5))
        set_(
            self,
            "outer_radius",
            require_real("spiral", "outer_radius", self.outer_radius, "m", 0.0, 2.0),
        )
        set_(self, "speed", require_real("spiral", "speed", self.speed, "m/s", 0.0, 0.5))
        require_choice("spiral", "direction", self.direction, ("ccw", "cw"))


class Spiral:
    """An Archimedean spiral travelled at constant speed (implements ``Trajectory``).

    The start tangent is +x for both directions; "cw" is the mirror image of "ccw" in the x axis.

    Args:
        params: the spiral's parameters.
    """

    def __init__(self, params: SpiralParams) -> None:
        self.params = params
        self._b = b = params.pitch / (2.0 * math.pi)  # [m/rad]
        self._sign = 1.0 if params.direction == "ccw" else -1.0
        self._speed = params.speed
        self._theta_end = theta_end = params.outer_radius / b  # [rad]
        self._length = length = _arc_length(theta_end, b)
        self._duration = length / params.speed

        # theta at evenly spaced u = sqrt(s): theta(u) is close to linear away from the centre
        # (theta ~ sqrt(2 s / b)), so linear interpolation in u is a good first guess. The table
        # itself is solved by Newton from an upper bound (s(theta) >= b theta and
        # s(theta) >= b theta^2 / 2), which converges monotonically since s is convex.
        self._inv_b = 1.0 / b  # [rad/m]
        self._sqrt_2_inv_b = math.sqrt(2.0 / b)  # [rad/sqrt(m)]
        self._hu = math.sqrt(length) / _TABLE_CELLS  # table spacing in u [sqrt(m)]
        self._inv_hu = 1.0 / self._hu  # [1/sqrt(m)]
        u_tab = np.arange(_TABLE_CELLS + 1) * self._hu  # (N+1,) [sqrt(m)]
        s_tab = np.minimum(u_tab * u_tab, length)  # (N+1,) [m]
        theta = np.minimum(s_tab / b, np.sqrt(2.0 * s_tab / b))  # (N+1,) [rad]
        for _ in range(200):
            step = (_arc_length_v(theta, b) - s_tab) / (b * np.sqrt(1.0 + theta * theta))
            theta = np.maximum(theta - step, 0.0)
            if np.all(np.abs(step) <= 1e-15 * (1.0 + theta)):
                break
        theta[0], theta[-1] = 0.0, theta_end
        self._theta_tab = theta.tolist()  # (N+1,) [rad]
        self._slope_tab = (np.diff(theta) / self._hu).tolist()  # (N,) [rad/sqrt(m)]
        self._u_tab_arr = u_tab
        self._theta_tab_arr = theta

        self._end = self._point(theta_end)

        phi = np.linspace(0.0, 2.0 * math.pi, _PATCH_VERTICES, endpoint=False)  # (K,) [rad]
        self._patch = params.outer_radius * np.stack((np.cos(phi), np.sin(phi)), axis=1)  # (K, 2)

    @property
    def length(self) -> float:
        """Arc length from the centre to ``outer_radius`` [m]."""
        return self._length

    @property
    def duration(self) -> float:
        """Time to travel the whole spiral at ``speed`` [s]."""
        return self._duration

    def theta_at(self, s: float) -> float:
        """Inverts the arc length: the spiral angle reached after travelling ``s``.

        Args:
            s: arc length from the centre [m], in [0, length].

        Returns:
            The angle theta [rad], in [0, outer_radius / b], with s(theta) = s to machine precision.
        """
        b = self._b
        if s <= 0.0:
            return 0.0
        if s >= self._length:
            return self._theta_end
        u = math.sqrt(s)
        i = int(u * self._inv_hu)
        if i >= _TABLE_CELLS:
            i = _TABLE_CELLS - 1
        theta = self._theta_tab[i] + (u - i * self._hu) * self._slope_tab[i]
        # Never start above the closed-form upper bounds of theta (near the centre the table's
        # linear interpolation overestimates).
        upper = s * self._inv_b
        if u * self._sqrt_2_inv_b < upper:
            upper = u * self._sqrt_2_inv_b
        if theta > upper:
            theta = upper
        sqrt, asinh = math.sqrt, math.asinh
        for _ in range(_NEWTON_MAX):
            root = sqrt(1.0 + theta * theta)
            step = (0.5 * b * (theta * root + asinh(theta)) - s) / (b * root)
            theta -= step
            if abs(step) <= _NEWTON_RTOL * theta:
                break
        if theta < 0.0:
            return 0.0
        return theta if theta < self._theta_end else self._theta_end

    def _point(self, theta: float) -> tuple[float, float]:
        r = self._b * theta
        return (r * math.cos(theta), self._sign * r * math.sin(theta))

    def sample(self, t: float) -> TrajectorySample:
        """Samples the spiral.

        Args:
            t: time since the start [s].

        Returns:
            Position [m] and velocity [m/s] (the exact unit tangent times ``speed``) at ``t``; the
            end point with zero velocity, progress 1.0 and done True for t >= duration.

        Raises:
            ValueError: if ``t`` is negative or NaN.
        """
        if not t >= 0.0:
            check_time(t)
        if t >= self._duration:
            return TrajectorySample(np.array(self._end), np.zeros(2), 1.0, True)
        s = self._speed * t  # arc length travelled [m]
        theta = self.theta_at(s)
        c, sn = math.cos(theta), math.sin(theta)
        r = self._b * theta
        # d/dtheta (theta cos, theta sin) = (cos - theta sin, sin + theta cos), norm sqrt(1+theta^2)
        k = self._speed / math.sqrt(1.0 + theta * theta)
        sign = self._sign
        progress = s / self._length
        return TrajectorySample(
            np.array((r * c, sign * r * sn)),
            np.array(((c - theta * sn) * k, sign * (sn + theta * c) * k)),
            progress if progress < 1.0 else 1.0,
            False,
        )

    def patch_polygon(self) -> np.ndarray:
        """A regular polygon inscribed in the disc of ``outer_radius`` about the start point.

        Returns:
            Vertices [m], counter-clockwise; shape (256, 2).
        """
        return self._patch.copy()

    def path(self, n: int) -> np.ndarray:
        """Points along the spiral, evenly spaced in arc length.

        Args:
            n: number of points, >= 2.

        Returns:
            Points [m]; shape (n, 2); first = origin, last = end point.

        Raises:
            ValueError: if ``n`` is not an integer >= 2.
        """
        check_point_count(n)
        b = self._b
        s = np.linspace(0.0, self._length, int(n))  # (n,) [m]
        u = np.sqrt(s)  # (n,) [sqrt(m)]
        theta = np.interp(u, self._u_tab_arr, self._theta_tab_arr)  # (n,) [rad]
        theta = np.minimum(theta, np.minimum(s / b, u * self._sqrt_2_inv_b))  # (n,) [rad]
        for _ in range(_NEWTON_MAX):
            theta = theta - (_arc_length_v(theta, b) - s) / (b * np.sqrt(1.0 + theta * theta))
        theta = np.clip(theta, 0.0, self._theta_end)
        theta[0], theta[-1] = 0.0, self._theta_end
        r = b * theta  # (n,) [m]
        pts = np.stack((r * np.cos(theta), self._sign * r * np.sin(theta)), axis=1)  # (n, 2) [m]
        pts[-1] = self._end
        return pts

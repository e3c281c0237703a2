"""Raster (boustrophedon) trajectory: parallel passes joined by short step-over segments.

Pass 1 runs along ``start_direction`` for ``width``; a step-over of ``step_over`` follows along the
perpendicular axis (+y for the x directions, +x for the y directions); pass 2 runs back the
opposite way, and so on, ``passes`` passes in all. The path is travelled at constant speed; the
direction changes at the corners are instantaneous.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from controller.trajectory import (
    TrajectorySample,
    check_point_count,
    check_time,
    require_choice,
    require_int,
    require_real,
)

_DIRECTIONS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    # start direction -> (unit vector of pass 1, unit vector of the step-over)
    "+x": ((1.0, 0.0), (0.0, 1.0)),
    "-x": ((-1.0, 0.0), (0.0, 1.0)),
    "+y": ((0.0, 1.0), (1.0, 0.0)),
    "-y": ((0.0, -1.0), (1.0, 0.0)),
}


@dataclass(frozen=True)
class RasterParams:
    """Parameters of a raster pattern.

    Attributes:
        width: length of each pass [m], in (0, 5].
        step_over: distance between neighbouring passes [m], in (0, 1].
        passes: number of passes [-], an integer in [1, 1000].
        speed: tangential speed [m/s], in (0, 0.5].
        start_direction: direction of the first pass, one of "+x", "-x", "+y", "-y".

    Raises:
        ParameterError: if a field is out of its range; the message names the field, the value
            and the range.
    """

    width: float
    step_over: float
    passes: int
    speed: float
    start_direction: str = "+x"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "width", require_real("raster", "width", self.width, "m", 0.0, 5.0))
        set_(self, "step_over", require_real("raster", "step_over", self.step_over, "m", 0.0, 1.0))
        set_(self, "passes", require_int("raster", "passes", self.passes, 1, 1000))
        set_(self, "speed", require_real("raster", "speed", self.speed, "m/s", 0.0, 0.5))
        require_choice("raster", "start_direction", self.start_direction, tuple(_DIRECTIONS))


class Raster:
    """A raster pattern travelled at constant speed (implements ``Trajectory``).

    Args:
        params: the pattern's parameters.
    """

    def __init__(self, params: RasterParams) -> None:
        self.params = params
        w, h, n = params.width, params.step_over, params.passes
        (ux, uy), (px, py) = _DIRECTIONS[params.start_direction]
        self._speed = params.speed
        self._length = n * w + (n - 1) * h
        self._duration = self._length / self._speed

        # Segments in path order, each (start arc length [m], start point x, y [m], unit direction
        # x, y [-], length [m]). Start points are in closed form: no accumulated rounding.
        def point(along: float, across: float) -> tuple[float, float]:
            return (along * ux + across * px, along * uy + across * py)

        segs: list[tuple[float, float, float, float, float, float]] = []
        for k in range(n):
            along = 0.0 if k % 2 == 0 else w  # pass start, along the pass-1 axis [m]
            sign = 1.0 if k % 2 == 0 else -1.0
            # "+ 0.0" turns -0.0 into 0.0 in the direction vectors.
            segs.append((k * (w + h), *point(along, k * h), sign * ux + 0.0, sign * uy + 0.0, w))
            if k < n - 1:  # step-over from the end of pass k
                segs.append((k * (w + h) + w, *point(w - along, k * h), px, py, h))
        self._segs = segs
        self._s0 = [seg[0] for seg in segs]  # (S,) segment start arc lengths [m], for bisect
        across_end = (n - 1) * h
        self._end = point(w if (n - 1) % 2 == 0 else 0.0, across_end)

        # Vectorised copies for path().
        arr = np.array(segs)  # (S, 6)
        self._s0_arr = arr[:, 0]  # (S,) [m]
        self._p0_arr = arr[:, 1:3]  # (S, 2) [m]
        self._dir_arr = arr[:, 3:5]  # (S, 2) [-]
        self._len_arr = arr[:, 5]  # (S,) [m]

        xs = (0.0, w * ux, w * ux + across_end * px, across_end * px)
        ys = (0.0, w * uy, w * uy + across_end * py, across_end * py)
        x_lo, x_hi, y_lo, y_hi = min(xs), max(xs), min(ys), max(ys)
        self._patch = np.array(
            [[x_lo, y_lo], [x_hi, y_lo], [x_hi, y_hi], [x_lo, y_hi]]
        )  # (4, 2) [m], counter-clockwise

    @property
    def length(self) -> float:
        """Path length [m]: passes * width + (passes - 1) * step_over."""
        return self._length

    @property
    def duration(self) -> float:
        """Time to travel the whole path at ``speed`` [s]."""
        return self._duration

    def sample(self, t: float) -> TrajectorySample:
        """Samples the raster.

        At a corner the velocity is that of the segment being entered.

        Args:
            t: time since the start [s].

        Returns:
            Position [m] and velocity [m/s] at ``t``; the end point with zero velocity, progress
            1.0 and done True for t >= duration.

        Raises:
            ValueError: if ``t`` is negative or NaN.
        """
        if not t >= 0.0:
            check_time(t)
        if t >= self._duration:
            return TrajectorySample(np.array(self._end), np.zeros(2), 1.0, True)
        s = self._speed * t  # arc length travelled [m]
        s_start, x0, y0, dx, dy, seg_len = self._segs[bisect_right(self._s0, s) - 1]
        u = s - s_start
        if u > seg_len:  # rounding at the very end of the path
            u = seg_len
        v = self._speed
        progress = s / self._length
        return TrajectorySample(
            np.array((x0 + dx * u, y0 + dy * u)),
            np.array((dx * v, dy * v)),
            progress if progress < 1.0 else 1.0,
            False,
        )

    def patch_polygon(self) -> np.ndarray:
        """The rectangle width x (passes - 1) * step_over swept by the pass centre lines.

        Returns:
            Vertices [m], counter-clockwise; shape (4, 2). Degenerate (zero area) for one pass.
        """
        return self._patch.copy()

    def path(self, n: int) -> np.ndarray:
        """Points along the raster, evenly spaced in arc length.

        Args:
            n: number of points, >= 2.

        Returns:
            Points [m]; shape (n, 2); first = origin, last = end point.

        Raises:
            ValueError: if ``n`` is not an integer >= 2.
        """
        check_point_count(n)
        s = np.linspace(0.0, self._length, int(n))  # (n,) [m]
        k = np.searchsorted(self._s0_arr, s, side="right") - 1  # (n,)
        u = np.minimum(s - self._s0_arr[k], self._len_arr[k])  # (n,) [m]
        pts = self._p0_arr[k] + self._dir_arr[k] * u[:, None]  # (n, 2) [m]
        pts[-1] = self._end
        return pts

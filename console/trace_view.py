"""The tool's trace in the surface's own coordinates, as a uPlot scatter in the GUI panel.

On a pipe: axial position (x) against arc length (y); on a plane: its in-plane x, y; on a
sphere: longitude and latitude arcs (``console.surface_coords``). The points are split into three
series by pressing force, below / within / above ``setpoint ± band``, so the plot is coloured by
force. The last ``SAMPLES`` in-contact samples on the current surface are kept and at most
``MAX_POINTS`` are sent (evenly strided, newest kept), sorted along x as uPlot wants.

``TraceHistory`` holds the samples (no viser: tested without a browser).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from console import surface_coords
from console.surfaces import Shape

SAMPLES = 3000  # in-contact samples kept
MAX_POINTS = 600  # points sent to the browser per redraw
CONTACT_FORCE = 2.0  # [N] below this the tool is not on the surface
RANGE_STEP = 0.05  # [m] axis ranges snap outward to this (fewer scale updates)


def force_band(setpoint: float) -> float:
    """Half-width of the "on setpoint" band [N]: 10 % of the setpoint, at least 2 N."""
    return max(2.0, 0.1 * setpoint)


class TraceHistory:
    """The in-contact trace on one surface: (u, v) [m] and pressing force [N] per sample."""

    def __init__(self, samples: int = SAMPLES, max_points: int = MAX_POINTS) -> None:
        self.max_points = max_points
        self.surface: int | None = None
        self.version = 0  # counts changes: an unchanged trace need not be sent again
        self._samples: deque[tuple[float, float, float]] = deque(maxlen=samples)

    def __len__(self) -> int:
        return len(self._samples)

    def add(self, surface: int, u: float, v: float, force: float) -> None:
        """Appends a sample; a new surface starts a new trace."""
        if surface != self.surface:
            self._samples.clear()
            self.surface = surface
        self._samples.append((u, v, force))
        self.version += 1

    def clear(self) -> None:
        self._samples.clear()
        self.surface = None
        self.version += 1

    def data(self, setpoint: float) -> tuple[np.ndarray, ...] | None:
        """``(u, v below, v within, v above)``, NaN where a point is in another series, sorted
        by u, at most ``max_points``; None below two samples."""
        if len(self._samples) < 2:
            return None
        a = np.array(self._samples)
        step = math.ceil(len(a) / self.max_points)
        a = a[::-1][::step][::-1]
        a = a[np.argsort(a[:, 0], kind="stable")]
        u, v, f = a[:, 0], a[:, 1], a[:, 2]
        band = force_band(setpoint)
        below, above = f < setpoint - band, f > setpoint + band
        within = ~(below | above)
        return u, *(np.where(m, v, np.nan) for m in (below, within, above))


def _snap_range(values: np.ndarray) -> tuple[float, float]:
    lo = math.floor(float(np.nanmin(values)) / RANGE_STEP) * RANGE_STEP
    hi = math.ceil(float(np.nanmax(values)) / RANGE_STEP) * RANGE_STEP
    return (lo, hi) if hi > lo else (lo - RANGE_STEP, hi + RANGE_STEP)


def _series(label: str, color: str) -> uplot.Series:
    return uplot.Series(
        label=label,
        stroke=color,
        width=0,
        points=uplot.Series_Points(show=True, size=4, stroke=color, fill=color),
    )


class TracePlot:
    """The uPlot of the trace in surface coordinates.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.history = TraceHistory()
        self.shapes: list[Shape] = []
        self._last_tick = -1
        self._setpoint = 25.0
        self._ranges: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._drawn: tuple[int, float] | None = None  # (history version, setpoint) last sent
        self.redraws = 0  # data updates sent
        nan2 = np.full(2, np.nan)
        self.handle = server.gui.add_uplot(
            data=(np.array([0.0, RANGE_STEP]), nan2, nan2, nan2),
            series=(
                uplot.Series(label="u [m]"),
                _series("below setpoint", "#1f77b4"),
                _series("on setpoint", "#2ca02c"),
                _series("above setpoint", "#d62728"),
            ),
            title="Trace on the surface",
            scales={"x": uplot.Scale(time=False, auto=False), "y": uplot.Scale(auto=False)},
            aspect=1.2,
        )

    def set_surfaces(self, shapes: list[Shape]) -> None:
        self.shapes = list(shapes)
        self.history.clear()

    def clear(self) -> None:
        """Forgets the trace and shows it empty; the next state counts, even the last."""
        self.history.clear()
        self._last_tick = -1
        nan2 = np.full(2, np.nan)
        self.handle.data = (np.array([0.0, RANGE_STEP]), nan2, nan2, nan2)
        self._ranges = None
        self._drawn = None

    def add(self, state: Any) -> None:
        """Records one ControllerState in contact (ignored if None or already seen)."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        self._setpoint = float(state.force_setpoint)
        if float(state.press_force) < CONTACT_FORCE or not self.shapes:
            return
        p = state.contact_pose.position
        found = surface_coords.locate(self.shapes, np.array([p.x, p.y, p.z]))
        if found is not None:
            surface = self.shapes.index(found.shape)
            self.history.add(surface, found.u, found.v, float(state.press_force))

    def redraw(self) -> None:
        """Sends the downsampled trace (nothing below two samples, nothing when it is as last
        sent: viser sends a message per assignment)."""
        drawn = (self.history.version, self._setpoint)
        if drawn == self._drawn:
            return
        data = self.history.data(self._setpoint)
        if data is None:
            return
        self._drawn = drawn
        ranges = (_snap_range(data[0]), _snap_range(np.concatenate(data[1:])))
        if ranges != self._ranges:
            self._ranges = ranges
            x_label, y_label = surface_coords.AXIS_LABELS.get(
                self.shapes[self.history.surface or 0].kind, ("u [m]", "v [m]")
            )
            self.handle.scales = {
                "x": uplot.Scale(time=False, auto=False, range=ranges[0]),
                "y": uplot.Scale(auto=False, range=ranges[1]),
            }
            self.handle.title = f"Trace on the surface: {y_label} vs {x_label}"
        self.handle.data = data
        self.redraws += 1

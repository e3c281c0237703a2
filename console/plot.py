"""The console plots, one uPlot each in the GUI panel, over the last ``WINDOW`` seconds and
downsampled to at most ``MAX_POINTS`` points per series, redrawn at the app's ``PLOT_HZ``:

- pressing force: measured and setpoint [N];
- base velocity: the operator's base command x, y (as received) and the base command x, y sent
  to the base [m/s], base_link;
- tilt estimate [deg].

``History`` holds the samples and does the windowing and downsampling (no viser: tested
without a browser); each plot maps a ControllerState to its series values.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

WINDOW = 10.0  # plotted history [s]
MAX_POINTS = 250  # points per series sent to the browser


def state_stamp(state: Any) -> float:
    """A ControllerState's header stamp (controller monotonic clock) [s]."""
    return state.header.stamp.sec + state.header.stamp.nanosec * 1e-9


class History:
    """Timestamped samples of ``n`` series over the last ``window`` seconds.

    Args:
        n: number of series (values per sample).
        window: kept history [s], relative to the newest sample.
        max_points: points per series ``data`` returns at most.
    """

    def __init__(self, n: int, window: float = WINDOW, max_points: int = MAX_POINTS) -> None:
        self.n = n
        self.window = window
        self.max_points = max_points
        self._samples: deque[tuple[float, ...]] = deque()

    def __len__(self) -> int:
        return len(self._samples)

    def clear(self) -> None:
        """Forgets every sample."""
        self._samples.clear()

    def add(self, stamp: float, values: Sequence[float]) -> None:
        """Appends one sample; a stamp older than the newest one (controller restart) clears."""
        if len(values) != self.n:
            raise ValueError(f"expected {self.n} values, got {len(values)}")
        if self._samples and stamp < self._samples[-1][0]:
            self._samples.clear()
        self._samples.append((float(stamp), *(float(v) for v in values)))
        while stamp - self._samples[0][0] > self.window:
            self._samples.popleft()

    def data(self) -> tuple[np.ndarray, ...] | None:
        """``(t, series_1, ..., series_n)``, t relative to the newest sample (0) [s], at most
        ``max_points`` points, always including the newest sample; None below two samples."""
        if len(self._samples) < 2:
            return None
        data = np.array(self._samples)
        step = math.ceil(len(data) / self.max_points)
        data = data[::-1][::step][::-1]  # keep the newest sample
        t = data[:, 0] - data[-1, 0]
        return (t, *(data[:, i] for i in range(1, self.n + 1)))


class _Plot:
    """One uPlot fed from ControllerStates: ``values(state)`` gives the sample of each series."""

    def __init__(
        self,
        server: viser.ViserServer,
        title: str,
        series: tuple[uplot.Series, ...],
        values: Callable[[Any], Sequence[float]],
    ) -> None:
        self._values = values
        self._last_tick = -1
        self.history = History(len(series))
        self._empty = (np.array([-WINDOW, 0.0]), *(np.zeros(2) for _ in series))
        self.handle = server.gui.add_uplot(
            data=self._empty,
            series=(uplot.Series(label="t [s]"), *series),
            title=title,
            scales={"x": uplot.Scale(time=False), "y": uplot.Scale(auto=True)},
            aspect=1.6,
        )

    def add(self, state: Any) -> None:
        """Records one ControllerState, once per control tick."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        self.history.add(state_stamp(state), self._values(state))

    def redraw(self) -> None:
        """Sends the downsampled history (nothing below two samples)."""
        data = self.history.data()
        if data is not None:
            self.handle.data = data

    def clear(self) -> None:
        """Forgets the history and shows an empty plot; the next state counts, even the last."""
        self.history.clear()
        self._last_tick = -1
        self.handle.data = self._empty


class ForcePlot(_Plot):
    """Measured pressing force and setpoint [N]."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(
            server,
            "Pressing force",
            (
                uplot.Series(label="measured [N]", stroke="#d62728", width=2),
                uplot.Series(label="setpoint [N]", stroke="#1f77b4", width=1, dash=(6, 4)),
            ),
            lambda s: (s.press_force, s.force_setpoint),
        )


class BaseVelocityPlot(_Plot):
    """Operator's base command x, y vs the base command sent x, y [m/s], base_link."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(
            server,
            "Base velocity",
            (
                uplot.Series(label="operator x [m/s]", stroke="#1f77b4", width=1, dash=(6, 4)),
                uplot.Series(label="operator y [m/s]", stroke="#ff7f0e", width=1, dash=(6, 4)),
                uplot.Series(label="sent x [m/s]", stroke="#1f77b4", width=2),
                uplot.Series(label="sent y [m/s]", stroke="#ff7f0e", width=2),
            ),
            lambda s: (
                s.operator_base_command.linear.x,
                s.operator_base_command.linear.y,
                s.base_command.linear.x,
                s.base_command.linear.y,
            ),
        )


class TiltPlot(_Plot):
    """Tool tilt estimated from the contact torques [deg]."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(
            server,
            "Tilt estimate",
            (uplot.Series(label="tilt [deg]", stroke="#2ca02c", width=2),),
            lambda s: (math.degrees(s.tilt_estimate),),
        )


class ConsolePlots:
    """All the console plots: force, base velocity, tilt.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.force = ForcePlot(server)
        self.base_velocity = BaseVelocityPlot(server)
        self.tilt = TiltPlot(server)

    @property
    def plots(self) -> tuple[_Plot, ...]:
        return (self.force, self.base_velocity, self.tilt)

    def add(self, state: Any) -> None:
        """Records one ControllerState in every plot (ignored if None or already seen)."""
        for plot in self.plots:
            plot.add(state)

    def redraw(self) -> None:
        """Redraws every plot."""
        for plot in self.plots:
            plot.redraw()

    def clear(self) -> None:
        """Empties every plot."""
        for plot in self.plots:
            plot.clear()

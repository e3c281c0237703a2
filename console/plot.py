"""The force plot: measured pressing force and setpoint over the last ``WINDOW`` seconds, one
uPlot in the GUI panel, downsampled to at most ``MAX_POINTS`` points per series."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

WINDOW = 10.0  # plotted history [s]
MAX_POINTS = 250  # points per series sent to the browser


class ForcePlot:
    """Keeps the force history and redraws the uPlot.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self._samples: deque[tuple[float, float, float]] = deque()
        self._last_tick = -1
        self.handle = server.gui.add_uplot(
            data=(np.array([-WINDOW, 0.0]), np.zeros(2), np.zeros(2)),
            series=(
                uplot.Series(label="t [s]"),
                uplot.Series(label="measured [N]", stroke="#d62728", width=2),
                uplot.Series(label="setpoint [N]", stroke="#1f77b4", width=1, dash=(6, 4)),
            ),
            title="Pressing force",
            scales={"x": uplot.Scale(time=False), "y": uplot.Scale(auto=True)},
            aspect=1.6,
        )

    def add(self, state: Any) -> None:
        """Records one ControllerState (controller monotonic stamp, force, setpoint)."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        stamp = state.header.stamp.sec + state.header.stamp.nanosec * 1e-9
        self._samples.append((stamp, float(state.press_force), float(state.force_setpoint)))
        while self._samples and stamp - self._samples[0][0] > WINDOW:
            self._samples.popleft()

    def redraw(self) -> None:
        """Sends the downsampled history, time relative to the newest sample."""
        if len(self._samples) < 2:
            return
        data = np.array(self._samples)
        step = max(1, len(data) // MAX_POINTS)
        data = data[::-1][::step][::-1]  # keep the newest sample
        t = data[:, 0] - data[-1, 0]
        self.handle.data = (t, data[:, 1], data[:, 2])

"""The coverage map in the console: worked cells painted on the 3-D surfaces, the uniformity
figure and a reset button (``console.coverage`` holds the accumulation).

Each ControllerState's contact point is located on the nearest scenario surface; its work goes
into the map. The painted cloud (one point per worked cell, just off the surface, coloured from
blue through green to red by work relative to the 95th-percentile cell) is redrawn at the app's
``COVERAGE_HZ`` and only when the map changed.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
import viser

from console import surface_coords
from console.coverage import CoverageMap, PrestonAccumulator, Uniformity
from console.plot import state_stamp
from console.surfaces import Shape

LIFT = 0.004  # painted points sit this far off the surface [m]
MAX_PAINTED = 20_000  # cells sent to the browser at most
_STOPS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_RGB = np.array(
    [[40, 60, 200], [30, 170, 220], [40, 190, 70], [240, 210, 40], [220, 40, 30]], dtype=float
)


def work_colors(work: np.ndarray, reference: float) -> np.ndarray:
    """Blue (no work) → cyan → green → yellow → red (``reference`` or more), uint8 (N, 3)."""
    s = np.clip(work / max(reference, 1e-12), 0.0, 1.0)
    return np.stack([np.interp(s, _STOPS, _RGB[:, c]) for c in range(3)], axis=1).astype(np.uint8)


def uniformity_text(u: Uniformity) -> str:
    """The status line of a Uniformity."""
    if u.cells == 0:
        return "**Coverage:** nothing worked yet"
    cv = "-" if math.isnan(u.cv) else f"{100 * u.cv:.0f} %"
    return (
        f"**Coverage:** uniformity CV {cv} over {u.patch_area * 1e4:.0f} cm² ({u.total_work:.1f} J)"
    )


class CoverageView:
    """Owns the coverage map, its scene cloud and its GUI.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.map = CoverageMap()
        self.accumulator = PrestonAccumulator(self.map)
        self.shapes: list[Shape] = []
        self._lock = threading.Lock()  # the reset button runs on viser's thread
        self._last_tick = -1
        self._drawn_version = -1
        self.uniformity = self.map.uniformity()
        self.cloud = server.scene.add_point_cloud(
            "/coverage",
            np.zeros((1, 3), dtype=np.float32),
            np.zeros((1, 3), dtype=np.uint8),
            point_size=0.011,
            point_shape="square",
            visible=False,
        )
        with server.gui.add_folder("Coverage"):
            self.text = server.gui.add_markdown(uniformity_text(self.uniformity))
            self.reset_button = server.gui.add_button("Reset coverage")
        self.reset_button.on_click(lambda _: self.reset())

    @property
    def status_line(self) -> str:
        """The uniformity line of the status text."""
        return uniformity_text(self.uniformity)

    def set_surfaces(self, shapes: list[Shape]) -> None:
        """The surfaces work is located on (from the description)."""
        with self._lock:
            self.shapes = list(shapes)
            self.map.reset()
            self.accumulator.reset()

    def reset(self) -> None:
        """Forgets the work done so far; the state in hand counts again (after a seek in a
        replay it may be the first from the new position)."""
        with self._lock:
            self.map.reset()
            self.accumulator.reset()
            self._last_tick = -1

    def observe(self, state: Any) -> None:
        """Accumulates one ControllerState (ignored if None or already seen)."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        p = state.contact_pose.position
        pos = np.array([p.x, p.y, p.z])
        with self._lock:
            found = surface_coords.locate(self.shapes, pos)
            surface = None if found is None else self.shapes.index(found.shape)
            uv = (0.0, 0.0) if found is None else (found.u, found.v)
            speed = math.hypot(state.tool_twist.linear.x, state.tool_twist.linear.y)
            self.accumulator.observe(
                state_stamp(state), surface, uv, float(state.press_force), speed, str(state.mode)
            )

    def redraw(self) -> None:
        """Repaints the cloud and the uniformity text if the map changed."""
        with self._lock:
            if self.map.version == self._drawn_version:
                return
            self._drawn_version = self.map.version
            surfaces, u, v, work = self.map.cells()
            self.uniformity = self.map.uniformity()
        _set(self.text, uniformity_text(self.uniformity))
        if work.size == 0:
            self.cloud.visible = False
            return
        if work.size > MAX_PAINTED:  # keep the most worked cells
            keep = np.argsort(work)[-MAX_PAINTED:]
            surfaces, u, v, work = surfaces[keep], u[keep], v[keep], work[keep]
        points = np.empty((work.size, 3))
        for index in np.unique(surfaces):
            shape = self.shapes[int(index)]
            sel = surfaces == index
            points[sel] = surface_coords.point(shape, u[sel], v[sel]) + LIFT * (
                surface_coords.normal(shape, u[sel], v[sel])
            )
        self.cloud.points = points.astype(np.float32)
        self.cloud.colors = work_colors(work, float(np.percentile(work, 95)))
        self.cloud.visible = True


def _set(markdown: Any, content: str) -> None:
    if markdown.content != content:
        markdown.content = content

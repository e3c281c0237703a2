"""The dexterity assistant in the console: gauges for the arm's manipulability, reach margin and
joint-limit margin, and an arrow at the base showing where the base should go.

Everything comes from the ControllerState (``manipulability``, ``reach_margin``,
``joint_limit_margin``, ``dexterity_direction`` in base_link, ``dexterity_magnitude``) and the
base pose in ``joint_positions``; the manipulability warning threshold from the description's
parameters (``manipulability_warn``).

Gauges (0-100): manipulability on a log scale from the warning threshold (0) to
``MANIPULABILITY_FULL`` (100), or to ``FULL_OVER_WARN`` times the threshold when that is more
(the threshold may be set anywhere in (0, 1)); reach margin against ``REACH_FULL``; joint-limit
margin against ``JOINT_FULL``. Red below 25, yellow below 50, green above.
"""

from __future__ import annotations

import math
import tomllib
from typing import Any, Literal

import numpy as np
import viser

from transport.wire.toml_bounds import toml_problem

MANIPULABILITY_FULL = 0.1  # |det J_arm| near the UR5e's best (a sampled maximum is ~0.11)
MANIPULABILITY_WARN = 0.004  # default of the controller's manipulability_warn
FULL_OVER_WARN = 2.0  # the full gauge is at least this many times the warning threshold
REACH_FULL = 0.3  # reach margin shown as a full gauge [m]
JOINT_FULL = 1.0  # joint-limit margin shown as a full gauge [rad]
ARROW_LENGTH = 0.6  # arrow length at magnitude 1 [m]
ARROW_HEIGHT = 0.05  # arrow height above the floor [m]

GaugeColor = Literal["gray", "red", "yellow", "green"]


def manipulability_gauge(m: float, warn: float = MANIPULABILITY_WARN) -> float:
    """0 at (or below) the warning threshold, 100 at ``MANIPULABILITY_FULL`` (or at
    ``FULL_OVER_WARN × warn`` when that is more), log in between; NaN stays NaN (stopped)."""
    if not math.isfinite(m):
        return math.nan
    if not warn > 0.0 or m <= warn:
        return 0.0
    full = max(MANIPULABILITY_FULL, FULL_OVER_WARN * warn)  # log(full / warn) >= log 2 > 0
    return 100.0 * min(1.0, max(0.0, math.log(m / warn) / math.log(full / warn)))


def margin_gauge(margin: float, full: float) -> float:
    """``margin / full`` as 0-100 (NaN stays NaN)."""
    if not math.isfinite(margin):
        return math.nan
    return 100.0 * min(1.0, max(0.0, margin / full))


def gauge_color(value: float) -> GaugeColor:
    """Red below 25, yellow below 50, green otherwise (gray: NaN)."""
    if not math.isfinite(value):
        return "gray"
    return "red" if value < 25.0 else "yellow" if value < 50.0 else "green"


def suggestion_arrow(state: Any) -> np.ndarray | None:
    """The arrow (1, 2, 3) in odom from the base along the suggested direction, or None when
    there is no suggestion."""
    magnitude = float(state.dexterity_magnitude)
    d = state.dexterity_direction
    if not magnitude > 0.0 or len(state.joint_positions) < 3:
        return None
    x, y, yaw = (float(v) for v in state.joint_positions[:3])
    c, s = math.cos(yaw), math.sin(yaw)
    direction = np.array([c * d.x - s * d.y, s * d.x + c * d.y, 0.0])
    start = np.array([x, y, ARROW_HEIGHT])
    return np.array([[start, start + ARROW_LENGTH * magnitude * direction]])


def suggestion_text(state: Any) -> str:
    """One line saying what the assistant suggests."""
    magnitude = float(state.dexterity_magnitude)
    if not magnitude > 0.0:
        return "**Suggestion:** none (the arm is comfortable)"
    d = state.dexterity_direction
    heading = math.degrees(math.atan2(d.y, d.x))
    return f"**Suggestion:** move the base {heading:+.0f}° (base_link), {magnitude:.2f}"


class DexterityView:
    """The "Dexterity" folder and the suggestion arrow.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.warn = MANIPULABILITY_WARN
        self._last_tick = -1
        gui = server.gui
        with gui.add_folder("Dexterity"):
            self.text = gui.add_markdown("**Manipulability:** -")
            self.manipulability = gui.add_progress_bar(0.0, color="gray")
            self.reach_text = gui.add_markdown("**Reach margin:** -")
            self.reach = gui.add_progress_bar(0.0, color="gray")
            self.joint_text = gui.add_markdown("**Joint-limit margin:** -")
            self.joint = gui.add_progress_bar(0.0, color="gray")
            self.suggestion = gui.add_markdown("**Suggestion:** -")
        self.arrow = server.scene.add_arrows(
            "/dexterity_suggestion",
            np.zeros((1, 2, 3)),
            (255, 120, 0),
            shaft_radius=0.015,
            head_radius=0.035,
            head_length=0.08,
            visible=False,
        )

    def set_params(self, params_toml: str) -> None:
        """Reads ``manipulability_warn`` from the description's parameters."""
        if toml_problem(params_toml or ""):
            return
        try:
            value = tomllib.loads(params_toml or "").get("manipulability_warn")
        except (tomllib.TOMLDecodeError, RecursionError):
            return
        if isinstance(value, int | float) and value > 0:
            self.warn = float(value)

    def update_arrow(self, state: Any) -> None:
        """Moves the arrow (at the scene rate)."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        arrow = suggestion_arrow(state)
        if arrow is None:
            if self.arrow.visible:
                self.arrow.visible = False
            return
        self.arrow.points = arrow
        if not self.arrow.visible:
            self.arrow.visible = True

    def refresh(self, state: Any) -> None:
        """Updates the gauges and texts (at the status rate)."""
        if state is None:
            return
        m = float(state.manipulability)
        gauges = (
            (self.manipulability, manipulability_gauge(m, self.warn)),
            (self.reach, margin_gauge(float(state.reach_margin), REACH_FULL)),
            (self.joint, margin_gauge(float(state.joint_limit_margin), JOINT_FULL)),
        )
        for bar, value in gauges:
            shown = 0.0 if math.isnan(value) else round(value, 0)
            if bar.value != shown:
                bar.value = shown  # type: ignore[misc]  # viser 1.1: the setter exists
            color = gauge_color(value)
            if bar.color != color:
                bar.color = color
        _set(self.text, f"**Manipulability:** {_num(m, '.4f')} (warn < {self.warn:g})")
        _set(self.reach_text, f"**Reach margin:** {_num(float(state.reach_margin), '.3f')} m")
        joint = float(state.joint_limit_margin)
        _set(self.joint_text, f"**Joint-limit margin:** {_num(joint, '.2f')} rad")
        _set(self.suggestion, suggestion_text(state))


def _num(value: float, fmt: str) -> str:
    return "-" if not math.isfinite(value) else format(value, fmt)


def _set(markdown: Any, content: str) -> None:
    if markdown.content != content:
        markdown.content = content

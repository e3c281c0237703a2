"""Plays a scenario's timeline as an operator would: joystick values held (or ramped) between
entries, requests and parameter changes fired once at their time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.scenario import TimelineEntry


@dataclass(frozen=True, slots=True)
class ScriptTick:
    """What the operator does in one control period."""

    tool: np.ndarray  # (2,) [m/s]
    base: np.ndarray  # (3,) [m/s, m/s, rad/s]
    fired: tuple[TimelineEntry, ...]  # entries whose time came this tick


class OperatorScript:
    def __init__(self, timeline: tuple[TimelineEntry, ...]) -> None:
        self.timeline = timeline
        self._next = 0
        self._tool = np.zeros(2)
        self._base = np.zeros(3)
        # Current ramps: (start time, duration, from, to) per stick.
        self._tool_ramp = (0.0, 0.0, np.zeros(2), np.zeros(2))
        self._base_ramp = (0.0, 0.0, np.zeros(3), np.zeros(3))

    def tick(self, t: float) -> ScriptTick:
        """The operator's joystick at time t [s] and the entries that fire now (t ascending)."""
        fired = []
        while self._next < len(self.timeline) and self.timeline[self._next].t <= t + 1e-9:
            e = self.timeline[self._next]
            self._next += 1
            fired.append(e)
            if e.tool is not None:
                self._tool_ramp = (e.t, e.ramp, self._stick(self._tool_ramp, e.t), np.array(e.tool))
            if e.base is not None:
                self._base_ramp = (e.t, e.ramp, self._stick(self._base_ramp, e.t), np.array(e.base))
        return ScriptTick(
            tool=self._stick(self._tool_ramp, t),
            base=self._stick(self._base_ramp, t),
            fired=tuple(fired),
        )

    @staticmethod
    def _stick(ramp: tuple[float, float, np.ndarray, np.ndarray], t: float) -> np.ndarray:
        start, duration, a, b = ramp
        if duration <= 0.0 or t >= start + duration:
            return b
        return a + (b - a) * max(0.0, (t - start) / duration)

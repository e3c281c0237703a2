"""The console's "Trajectory" panel: which coverage path Teleop/Auto starts, and its parameters.

The folder sits below "Mode", closed at first (the joystick stays in view). A dropdown picks
raster or spiral; the inputs of the other kind are hidden. Raster: width [m], step over [m],
passes, start direction (+x, -x, +y, -y); spiral: pitch [m], outer radius [m], direction
(ccw, cw); both: speed [m/s]. The inputs' bounds are the controller's ranges
(``controller/raster.py``, ``controller/spiral.py``; an open lower end becomes the input's
step), and the panel shows the path's length and duration, computed as the controller does.

``send`` puts the chosen TrajectoryRequest (``cmd/trajectory``, a put) and waits for the
controller's event: ``trajectory set by console '<id>': <kind>`` or ``trajectory refused:
<reason>``. Teleop/Auto (``console.controls``) asks for automatic mode only after the former;
on a refusal the panel shows the controller's reason and the mode stays as it was. Once auto
is entered the controller's ``trajectory started (<length> m, <duration> s)`` is shown too.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass
from typing import Any

import viser

from console.link import ControllerLink

log = logging.getLogger(__name__)

KINDS = ("raster", "spiral")
RASTER_DIRECTIONS = ("+x", "-x", "+y", "-y")
SPIRAL_DIRECTIONS = ("ccw", "cw")
VERDICT_TIMEOUT = 2.0  # [s] for the controller's "trajectory set" or "refused" event
START_TIMEOUT = 1.0  # [s] for "trajectory started" once automatic mode was accepted


@dataclass(frozen=True, slots=True)
class Bound:
    """One number input: the TrajectoryRequest field, its label, the controller's range
    (``low`` excluded when ``low_open``, ``high`` included), the input's step and default."""

    field: str
    label: str
    low: float
    high: float
    low_open: bool
    step: float
    initial: float

    @property
    def gui_min(self) -> float:
        """The input's minimum: ``low``, or one step above it when ``low`` is excluded."""
        return self.low + self.step if self.low_open else self.low

    def allows(self, value: float) -> bool:
        """Whether the controller's range holds ``value``."""
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high


# The controller's ranges (RasterParams, SpiralParams); tests/console/test_trajectory_panel.py
# holds them to what the controller accepts.
RASTER_BOUNDS = (
    Bound("width", "Width [m]", 0.0, 5.0, True, 0.01, 0.3),
    Bound("step_over", "Step over [m]", 0.0, 1.0, True, 0.005, 0.03),
    Bound("passes", "Passes", 1, 1000, False, 1, 8),
)
SPIRAL_BOUNDS = (
    Bound("pitch", "Pitch [m]", 0.0, 0.5, True, 0.005, 0.03),
    Bound("outer_radius", "Outer radius [m]", 0.0, 2.0, True, 0.01, 0.1),
)
SPEED = Bound("speed", "Speed [m/s]", 0.0, 0.5, True, 0.005, 0.05)


@dataclass(frozen=True, slots=True)
class TrajectoryChoice:
    """What the panel asks for: ``kind`` and its fields (``ControllerLink.send_trajectory``)."""

    kind: str
    speed: float  # [m/s]
    fields: dict[str, Any]

    def length(self) -> float:
        """Path length [m], as ``Raster.length`` / ``Spiral.length`` compute it; NaN when a
        parameter is not positive."""
        f = self.fields
        if self.kind == "raster":
            w, h, n = float(f["width"]), float(f["step_over"]), int(f["passes"])
            return n * w + (n - 1) * h if w > 0.0 and h > 0.0 and n >= 1 else math.nan
        pitch, radius = float(f["pitch"]), float(f["outer_radius"])
        if not (pitch > 0.0 and radius > 0.0):
            return math.nan
        b = pitch / (2.0 * math.pi)  # r = b θ [m/rad]
        theta = radius / b  # [rad]
        return 0.5 * b * (theta * math.sqrt(1.0 + theta * theta) + math.asinh(theta))

    def duration(self) -> float:
        """Time to travel the path at ``speed`` [s]; NaN when it cannot be told."""
        return self.length() / self.speed if self.speed > 0.0 else math.nan

    def out_of_range(self) -> list[str]:
        """The fields outside the controller's ranges, e.g. ``["pitch"]``."""
        bounds = (*(RASTER_BOUNDS if self.kind == "raster" else SPIRAL_BOUNDS), SPEED)
        values = {**self.fields, "speed": self.speed}
        return [b.field for b in bounds if not b.allows(float(values[b.field]))]


def verdict_of(event: str, console_id: str) -> tuple[bool, str] | None:
    """The controller's answer to this console's TrajectoryRequest in one event text
    (``[level] text``, as ``ControllerLink.events`` keeps it): (True, "") when set,
    (False, reason) when refused, None when the event is not such an answer for this console.

    A refusal is this console's when it names it (``(console '<id>')`` after a range refusal,
    ``console '<id>' does not hold the lease``) or names no console (a message that did not
    decode, the controller shutting down).
    """
    text = event.split("] ", 1)[1] if event.startswith("[") and "] " in event else event
    me = f"console {console_id!r}"
    if text.startswith(f"trajectory set by {me}:"):
        return True, ""
    refused = "trajectory refused: "
    if not text.startswith(refused):
        return None
    reason = text[len(refused) :]
    suffix = f" ({me})"
    if reason.endswith(suffix):
        return False, reason[: -len(suffix)]
    if reason.startswith(f"{me} ") or "console '" not in reason:
        return False, reason
    return None


class TrajectoryPanel:
    """The "Trajectory" folder of one viser server.

    Args:
        server: the viser server.
        link: the controller link the request goes through.
        order: the folder's place among the GUI's top-level items (viser ``order``).
    """

    def __init__(
        self, server: viser.ViserServer, link: ControllerLink, order: float | None = None
    ) -> None:
        self.link = link
        self.result = ""  # the last outcome: set, refused and why, started
        self._lock = threading.Lock()  # one send at a time
        gui = server.gui
        with gui.add_folder("Trajectory", order=order, expand_by_default=False):
            self.kind: Any = gui.add_dropdown("Pattern", KINDS, initial_value="raster")
            self.inputs = {b.field: _number(gui, b) for b in (*RASTER_BOUNDS, *SPIRAL_BOUNDS)}
            self.start_direction: Any = gui.add_dropdown(
                "Start direction", RASTER_DIRECTIONS, initial_value="+x"
            )
            self.direction: Any = gui.add_dropdown(
                "Direction", SPIRAL_DIRECTIONS, initial_value="ccw"
            )
            self.speed = _number(gui, SPEED)
            self.summary = gui.add_markdown("")
        for handle in (self.kind, self.start_direction, self.direction, self.speed):
            handle.on_update(lambda _: self._refresh())
        for handle in self.inputs.values():
            handle.on_update(lambda _: self._refresh())
        self._refresh()

    def choice(self) -> TrajectoryChoice:
        """The trajectory the inputs describe."""
        v = {name: handle.value for name, handle in self.inputs.items()}
        if self.kind.value == "spiral":
            fields: dict[str, Any] = {
                "pitch": float(v["pitch"]),
                "outer_radius": float(v["outer_radius"]),
                "direction": str(self.direction.value),
            }
            return TrajectoryChoice("spiral", float(self.speed.value), fields)
        fields = {
            "width": float(v["width"]),
            "step_over": float(v["step_over"]),
            "passes": int(round(float(v["passes"]))),
            "start_direction": str(self.start_direction.value),
        }
        return TrajectoryChoice("raster", float(self.speed.value), fields)

    def send(self, timeout: float = VERDICT_TIMEOUT) -> str:
        """Puts the chosen trajectory and waits for the controller's verdict.

        Returns:
            "" when the controller set it, else why not (its refusal, commands off, no
            answer); shown in the panel either way.
        """
        with self._lock:
            choice = self.choice()
            link = self.link
            seen = link.event_count
            if not link.send_trajectory(choice.kind, choice.speed, **choice.fields):
                return self._show(False, link.commands_off or "not connected")
            event = link.first_event(
                lambda e: verdict_of(e, link.console_id) is not None, seen, timeout
            )
            if event is None:
                return self._show(False, f"the controller did not answer within {timeout:.1f} s")
            accepted, reason = verdict_of(event, link.console_id) or (False, event)
            log.info("console trajectory: %s %s -> %s", choice.kind, choice.fields, reason or "set")
            return self._show(accepted, reason, f"{choice.kind} set")

    def await_start(self, after: int, timeout: float = START_TIMEOUT) -> str | None:
        """Shows the controller's ``trajectory started (...)`` or ``automatic mode refused:
        ...`` event that follows the ``after``-th event; returns its text, None if neither
        came within ``timeout`` [s]."""
        event = self.link.first_event(
            lambda e: "trajectory started (" in e or "automatic mode refused" in e, after, timeout
        )
        if event is not None:
            text = event.split("] ", 1)[-1]
            self._show("started" in text, "" if "started" in text else text, text)
        return event

    # --- internals ----------------------------------------------------------------------------

    def _show(self, accepted: bool, reason: str, done: str = "") -> str:
        self.result = done if accepted else f"**refused:** {reason}"
        self._refresh()
        return "" if accepted else reason

    def _refresh(self) -> None:
        """Shows the kind's inputs only, the path's length and duration, and the last result."""
        spiral = self.kind.value == "spiral"
        for b in RASTER_BOUNDS:
            _show_input(self.inputs[b.field], not spiral)
        for b in SPIRAL_BOUNDS:
            _show_input(self.inputs[b.field], spiral)
        _show_input(self.start_direction, not spiral)
        _show_input(self.direction, spiral)
        choice = self.choice()
        length, duration = choice.length(), choice.duration()
        outside = choice.out_of_range()
        if outside:
            path = f"**Path:** outside the controller's range: {', '.join(outside)}"
        elif math.isfinite(duration):
            path = f"**Path:** {length:.2f} m, {duration:.1f} s"
        else:
            path = "**Path:** -"
        text = f"{path}  \n**Last:** {self.result}" if self.result else path
        if self.summary.content != text:
            self.summary.content = text


def _number(gui: Any, b: Bound) -> Any:
    integer = b.step == 1 and not b.low_open
    cast = int if integer else float
    return gui.add_number(
        b.label, cast(b.initial), min=cast(b.gui_min), max=cast(b.high), step=cast(b.step)
    )


def _show_input(handle: Any, visible: bool) -> None:
    if handle.visible != visible:  # every assignment is a message to each browser
        handle.visible = visible

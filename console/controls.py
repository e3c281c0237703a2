"""The console's GUI controls: lease, mode buttons, E-stop, the hold-to-run joystick sliders and
the status text.

Joystick. Five sliders (tool x, y [m/s]; base x, y [m/s], yaw rate [rad/s]) and an
"Enable (hold)" button: while it is held, ``on_hold`` fires at ``HOLD_HZ`` and each call puts one
OperatorCommand with the slider values and ``enable`` set. Nothing streams while it is not held.
When the calls stop (release, tab closed, browser gone), ``watch_release`` puts a single
``enable = False`` command (so the controller stops at once instead of waiting for its staleness
timeout) and snaps the sliders back to 0.

Hold-to-run. The controller moves only on fresh input with the deadman held
(``docs/control.md``): "Approach (hold)" asks for the approach at its first hold tick and then
streams ``enable`` with zero velocities while it is held; let go, the approach pauses. While this
console holds the lease, a tab commands and nothing is held (no Enable, no Approach, no gamepad
deadman), ``watch_release`` puts a released-deadman command (``enable = False``) at
``HEARTBEAT_HZ``: the operator is there with hands off, so the robot stands (in contact it keeps
pressing) instead of taking the operator for lost. When the console dies, freezes or loses its
link, or its commanding tab closes, the heartbeat stops with it, and after the controller's
``operator_lost_after`` an approach is given up and a contact left (retract).

Tabs. Every browser tab of the console shows these controls; one commands (``console.
command_seat``): the first to press Take control, Enable or a mode button. What the others press
(lease, modes, Enable) is ignored and their slider moves are put back; the E-STOP works from
every tab. Take over, on a watching tab, makes it the commander; if the commander holds Enable,
an ``enable = False`` goes first.

Reset asks the tab that pressed it to confirm, showing what is latched (the controller's fault,
the robot's), before ``reset`` is sent.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from console import confirm_dialog
from console.command_seat import CommandSeat
from console.flags import FlagHysteresis
from console.link import ControllerLink
from console.trajectory_panel import TrajectoryPanel

log = logging.getLogger(__name__)

HOLD_HZ = 20.0  # command rate while Enable is held [Hz]
RELEASE_AFTER = 0.2  # no hold callback for this long counts as released [s]
HEARTBEAT_HZ = 10.0  # released-deadman commands while holding the lease, hands off [Hz]
TOOL_MAX = 0.1  # tool speed slider range [m/s]
BASE_MAX = 0.2  # base speed slider range [m/s]
YAW_MAX = 0.3  # yaw rate slider range [rad/s]


class Controls:
    """Builds the GUI panel and wires it to a ControllerLink.

    Args:
        server: the viser server.
        link: the controller link commands go through.
    """

    def __init__(self, server: viser.ViserServer, link: ControllerLink) -> None:
        self.link = link
        self.last_result = ""
        self._hold_lock = threading.Lock()
        self._last_hold: float | None = None
        self._hold_moves = False  # the hold in progress is Enable's (its sliders go back to 0)
        self._last_heartbeat = float("-inf")
        self.flag_filter = FlagHysteresis(on_after=0.1, off_after=0.5)  # status flags, debounced
        self.status_lines: list[Callable[[], str]] = []  # more status lines, e.g. coverage
        self.trajectory: TrajectoryPanel | None = None  # what Teleop/Auto starts (console.app)
        gui = server.gui
        self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.ALERT_OCTAGON)
        self.connection = gui.add_markdown("**Connection:** starting")
        self.lease_button = gui.add_button("Take control", color="blue")
        # Each tab's "this tab commands" line and Take over button, just above Take control.
        self.seat = CommandSeat(server, order=self.lease_button.order - 0.5)
        self.seat.on_take_over = self._take_over
        self.mode_folder = gui.add_folder("Mode")
        with self.mode_folder:
            self.tare = gui.add_button("Tare F/T")
            self.approach = gui.add_button("Approach (hold)")
            self.retract = gui.add_button("Retract")
            self.stop = gui.add_button("Stop")
            self.teleop_auto = gui.add_button("Teleop/Auto")
            self.reset = gui.add_button("Reset")
        with gui.add_folder("Joystick"):
            self.tool_x = gui.add_slider("Tool x [m/s]", -TOOL_MAX, TOOL_MAX, 0.005, 0.0)
            self.tool_y = gui.add_slider("Tool y [m/s]", -TOOL_MAX, TOOL_MAX, 0.005, 0.0)
            self.base_x = gui.add_slider("Base x [m/s]", -BASE_MAX, BASE_MAX, 0.01, 0.0)
            self.base_y = gui.add_slider("Base y [m/s]", -BASE_MAX, BASE_MAX, 0.01, 0.0)
            self.base_yaw = gui.add_slider("Base yaw [rad/s]", -YAW_MAX, YAW_MAX, 0.01, 0.0)
            self.enable = gui.add_button("Enable (hold)", color="green")
        with gui.add_folder("Status"):
            self.status = gui.add_markdown("waiting for the controller")
        self.estop.on_click(lambda _: self._mode("estop"))  # from every tab, always
        self.lease_button.on_click(lambda e: self._command(e, self._toggle_lease))
        self.tare.on_click(lambda e: self._command(e, lambda: self._mode("tare")))
        self.approach.on_hold(lambda e: self._on_approach_hold(e.client_id), callback_hz=HOLD_HZ)
        self.retract.on_click(lambda e: self._command(e, lambda: self._mode("retract")))
        self.stop.on_click(lambda e: self._command(e, lambda: self._mode("stop")))
        self.reset.on_click(lambda e: self._command(e, lambda: self._confirm_reset(e.client)))
        self.teleop_auto.on_click(lambda e: self._command(e, self._toggle_auto))
        self.enable.on_hold(lambda e: self._on_hold(e.client_id), callback_hz=HOLD_HZ)
        self.seat.guard(self.sliders)

    @property
    def sliders(self) -> list[Any]:
        """The five joystick sliders: tool x, y, base x, y, yaw."""
        return [self.tool_x, self.tool_y, self.base_x, self.base_y, self.base_yaw]

    # --- callbacks (viser's thread pool) ------------------------------------------------------

    def _command(self, event: Any, action: Callable[[], None]) -> None:
        """Runs ``action`` if the event's tab commands (or claims the free seat)."""
        if self.seat.claim(event.client_id):
            action()

    def _take_over(self, client_id: int) -> None:
        """Hands the seat to ``client_id``; a held Enable is released first (an
        ``enable = False`` and the sliders to 0), under the hold lock so no hold of the
        previous commander can follow it."""
        with self._hold_lock:
            held = self._last_hold is not None
            if not self.seat.hand_to(client_id):
                return
            if held:
                self._last_hold = None
                self.link.send_operator((0.0, 0.0), (0.0, 0.0, 0.0), enable=False)
        if held:
            for slider in self.sliders:
                slider.value = 0.0
        self.last_result = "take over: motion stopped first" if held else "take over"

    def _confirm_reset(self, client: Any) -> None:
        """Asks ``client``'s tab to confirm the reset, with what is latched."""
        if client is None:
            return
        text = f"**Latched:** {latched_cause(self.link.state, self.link.status)}"
        confirm_dialog.ask(
            client,
            "Reset the controller?",
            text + "  \nA reset clears it and the controller goes to idle.",
            lambda e: self._command(e, lambda: self._mode("reset")),
            confirm_label="Confirm reset",
        )

    def _mode(self, request: str) -> None:
        reply = self.link.mode(request)
        verdict = "accepted" if reply.ok else f"refused: {reply.reason}"
        self.last_result = f"{request}: {verdict} ({reply.rtt * 1e3:.1f} ms)"

    def _toggle_lease(self) -> None:
        action = "release" if self.link.holding else "acquire"
        reply = self.link.lease(action)
        verdict = "accepted" if reply.ok else f"refused: {reply.reason}"
        self.last_result = f"lease {action}: {verdict}"
        self._set_lease_label()

    def _set_lease_label(self) -> None:
        label = "Release" if self.link.holding else "Take control"
        if self.lease_button.label != label:  # every assignment is a message to each browser
            self.lease_button.label = label

    def _toggle_auto(self) -> None:
        state = self.link.state
        if state is not None and state.mode == "auto":
            self._mode("teleop")
            return
        if self.trajectory is None:
            self.last_result = "auto: no trajectory panel"
            return
        # The trajectory put and the mode query travel at different priorities: a mode query
        # that overtook the put would be refused for want of a trajectory, or start the one
        # set before. So auto is asked for only once the controller said it set this one.
        if refused := self.trajectory.send():
            self.last_result = f"auto: not asked: {refused}"
            return
        seen = self.link.event_count
        self._mode("auto")
        self.trajectory.await_start(seen)

    def _on_hold(self, client_id: int | None = None) -> None:
        """One hold tick of ``client_id``'s tab (None: the console's own code)."""
        with self._hold_lock:  # held while sending: a take-over's stop cannot overtake it
            if not self.seat.claim(client_id):
                return
            self._last_hold = time.monotonic()
            self._hold_moves = True
            self.link.send_operator(
                (float(self.tool_x.value), float(self.tool_y.value)),
                (float(self.base_x.value), float(self.base_y.value), float(self.base_yaw.value)),
                enable=True,
            )

    def _on_approach_hold(self, client_id: int | None = None) -> None:
        """One hold tick of Approach: the request at the hold's first tick (unless approaching
        already), the deadman held with zero velocities at every tick."""
        with self._hold_lock:
            if not self.seat.claim(client_id):
                return
            first = self._last_hold is None
            self._last_hold = time.monotonic()
            self._hold_moves = self._hold_moves and not first
            self.link.send_operator((0.0, 0.0), (0.0, 0.0, 0.0), enable=True)
        state = self.link.state
        if first and (state is None or state.mode != "approach"):
            self._mode("approach")

    # --- the app's loop -----------------------------------------------------------------------

    def watch_release(self, other_input: bool = False) -> None:
        """Notices the end of a hold (one ``enable = False`` command, sliders back to 0) and,
        hands off, puts the heartbeat (see the module).

        Args:
            other_input: another source streams the deadman held now (the gamepad).
        """
        now = time.monotonic()
        with self._hold_lock:
            last = self._last_hold
            released = last is not None and now - last > RELEASE_AFTER
            zero_sliders = released and self._hold_moves
            if released:
                self._last_hold = None
                self._hold_moves = False
            hands_off = self._last_hold is None and not other_input
            beat = (
                hands_off
                and not released
                and now - self._last_heartbeat >= 1.0 / HEARTBEAT_HZ
                and self.link.holding
                and self.seat.commander is not None
            )
            if released or beat:
                self._last_heartbeat = now
                self.link.send_operator((0.0, 0.0), (0.0, 0.0, 0.0), enable=False)
        if zero_sliders:  # an Approach hold leaves them: they were not its input
            for slider in self.sliders:
                slider.value = 0.0

    def observe_flags(self, state: Any, now: float) -> None:
        """Feeds the state's flags to the status hysteresis (call at the loop rate, not just
        at ``STATUS_HZ``, so that short runs are seen); ``now``: console monotonic time [s]."""
        if state is not None:
            self.flag_filter.update(state.flags, now)

    def refresh(self) -> None:
        """Updates the connection and status texts and the lease button."""
        link = self.link
        _set(self.connection, f"**Connection:** {link.connection()}")
        self._set_lease_label()
        s, st = link.state, link.status
        lines = []
        if s is not None:
            flags = ", ".join(self.flag_filter.shown) or "none"
            lines += [
                f"**Mode:** {s.mode} &nbsp; **Fault:** {s.fault}",
                f"**Force:** {s.press_force:.1f} N / setpoint {s.force_setpoint:.1f} N",
                f"**Flags:** {flags}",
            ]
        holder = st.lease_holder if st is not None else "?"
        mine = " (this console)" if link.holding else ""
        lines.append(f"**Lease holder:** {holder or 'nobody'}{mine}")
        if st is not None:  # robot fault kept until a reset; modes as last received
            modes = f"{st.safety_mode or '?'} / {st.robot_mode or '?'}"
            lines.append(
                f"**Robot:** {modes}, fault {st.robot_fault} {st.robot_fault_reason}".strip()
            )
            if st.recording_error:  # a full disk: the session goes on, unrecorded
                lines.append(f"**Recording FAILED:** {st.recording_error}; not recording")
        rt = link.round_trip()
        rtt = "-" if rt is None else f"{rt[0] * 1e3:.2f} ms (median {rt[1] * 1e3:.2f} ms)"
        lines.append(f"**Round trip:** {rtt}")
        lines += [line() for line in self.status_lines]
        if self.last_result:
            lines.append(f"**Last:** {self.last_result}")
        if link.events:
            lines.append(f"**Event:** {link.events[-1]}")
        _set(self.status, "  \n".join(lines))


def latched_cause(state: Any, status: Any) -> str:
    """What a reset would clear: the controller's fault and the robot's, as last received."""
    causes = []
    if state is not None and state.fault not in ("", "none"):
        causes.append(f"controller fault {state.fault} (mode {state.mode})")
    if status is not None and status.robot_fault not in ("", "none"):
        causes.append(f"robot fault {status.robot_fault} {status.robot_fault_reason}".strip())
    if causes:
        return "; ".join(causes)
    return "nothing" if state is not None or status is not None else "unknown (no controller yet)"


def _set(markdown: Any, content: str) -> None:
    """Assigns a markdown's content only when it changed (each assignment is sent)."""
    if markdown.content != content:
        markdown.content = content

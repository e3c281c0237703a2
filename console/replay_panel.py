"""The console's replay panel: a console joined to a replay (``omnisurf console --replay``)
shows a recording, never a robot.

Such a console's link listens under the replay's own root (``omnisurf_replay/<robot>/``,
``keys.REPLAY_ROOT``), where ``omnisurf replay`` publishes, and nothing it sends can reach a
robot: commands are off from the start and stay off (the link refuses every ``cmd/**`` put and
query, ``ControllerLink.commands_off``), and every operator control (the handles of the objects
given) is disabled, but the E-STOP: no state of the console disables a stop. A console of a live
robot has no replay panel and never listens to a replay's keys, so no replay (or peer posing as
one) can turn its commands off or hide its E-STOP.

While the replay's status (``omnisurf_replay/<robot>/replay/status``, docs/protocol.md) is fresh
the panel shows play/pause, the speed, a seek slider and the position under a REPLAY marker;
before the first status, or when it stops, the marker says it waits for the replay. While the
replay is paused (or ended) no state arrives: the link's connection reads ``replay paused``
(``replay ended``) instead of ``lost``. When the position jumps (a seek, a play that starts over;
``console.replay_seek``) or a state older than the last one arrives, the console forgets its
plots, trace and coverage (``take_rewind``): they were of another time.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable
from typing import Any

import viser

from console.command_seat import input_handles
from console.link import ControllerLink
from console.plot import state_stamp
from console.replay_seek import JUMPED, LATE, StatusPoint, classify
from transport.replay.client import ReplayControlClient
from transport.wire import codec, keys
from transport.wire import msgtypes as t

log = logging.getLogger(__name__)

STALE_AFTER = 1.5  # [s] without a replay status: the replay is gone
SEEK_QUIET = 0.8  # [s] after the operator moved the slider, the position does not move it
SPEEDS = ("0.1", "0.25", "0.5", "1", "2", "4")
COMMANDS_OFF = "replay: this console shows a recording; commands are off"
WAITING = (
    "## REPLAY\nWaiting for `omnisurf replay --robot {robot}`: this console shows a recording, "
    "never a robot."
)
PAUSED, ENDED = "replay paused", "replay ended"  # the connection while no state arrives


class ReplayPanel:
    """The replay marker and controls, and the command lock while a replay is shown.

    Args:
        server: the viser server.
        link: the console's link (its session carries the replay keys too).
        operator_controls: objects whose viser handles (attributes, and lists or dicts of them)
            are disabled while a replay is shown, e.g. the ``Controls`` and the tuning panel.
        never_disabled: handles left enabled whatever is shown (the E-STOP).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        link: ControllerLink,
        operator_controls: Iterable[Any],
        never_disabled: Iterable[Any] = (),
    ) -> None:
        self.link = link
        self.operator_controls = list(operator_controls)
        self._never = [id(h) for h in never_disabled]
        self.status: Any = None  # newest ReplayStatus
        self.active = False
        self._arrival: float | None = None
        self._client: ReplayControlClient | None = None
        self._subscriber: Any = None
        self._seek_quiet_until = 0.0
        self._point: StatusPoint | None = None  # of the newest status
        self._jumped = False  # the position jumped since take_rewind last looked
        self._state_stamp: float | None = None  # of the newest state take_rewind saw [s]
        self._lock = threading.Lock()
        link.quiet = self.quiet
        # Off for good, from before the link opens: this console shows a recording.
        link.commands_off = COMMANDS_OFF
        for handle in input_handles(self.operator_controls):
            if id(handle) not in self._never:
                handle.disabled = True
        gui = server.gui
        self.marker = gui.add_markdown(WAITING.format(robot=link.robot), order=-1000.0)
        self.folder = gui.add_folder("Replay", order=-999.0, visible=False)
        with self.folder:
            self.play_pause = gui.add_button("Pause", color="orange")
            self.speed: Any = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
            self.seek: Any = gui.add_slider("Position [s]", 0.0, 1.0, 0.01, 0.0)
        self.play_pause.on_click(lambda _: self._toggle())
        self.speed.on_update(self._on_speed)
        self.seek.on_update(self._on_seek)

    # --- lifecycle (after link.open, before the loop) ------------------------------------------

    def open(self, timeout: float = 0.5) -> None:
        """Subscribes to the replay status and asks once for it (after ``link.open``)."""
        session = self.link._session  # the link's own session: one connection per console
        if session is None:
            return
        robot = self.link.robot
        self._client = ReplayControlClient(session, robot, console_id=self.link.console_id)
        self._subscriber = session.declare_subscriber(keys.replay_status(robot), self._on_status)
        reply = self._client.send("status", timeout=timeout)
        if reply.status is not None:
            self._observe(reply.status)

    def close(self) -> None:
        """Undeclares the status subscriber."""
        if self._subscriber is not None:
            try:
                self._subscriber.undeclare()
            except Exception as exc:  # gone with the session
                log.debug("replay panel: undeclare failed: %s", exc)
            self._subscriber = None

    # --- the app's loop -----------------------------------------------------------------------

    def update(self, now: float | None = None) -> None:
        """Shows or hides the panel as the replay status is fresh or not; updates its texts."""
        now = time.monotonic() if now is None else now
        with self._lock:
            status, arrival = self.status, self._arrival
            fresh = status is not None and arrival is not None and now - arrival < STALE_AFTER
            if fresh != self.active:
                self._set_active(fresh)
        if not fresh:
            return
        state = "ended" if status.ended else "paused" if status.paused else "playing"
        _set(
            self.marker,
            f"## REPLAY\n**{status.file_name}** &nbsp; {status.position:.1f} / "
            f"{status.duration:.1f} s &nbsp; {status.speed:g}× &nbsp; {state}  \n"
            "A recording, not the robot: commands are off.",
        )
        label = "Play" if status.paused or status.ended else "Pause"
        if self.play_pause.label != label:
            self.play_pause.label = label
        if self.seek.max != max(status.duration, 0.01):
            self.seek.max = max(status.duration, 0.01)
        if now >= self._seek_quiet_until:
            self.seek.value = round(min(status.position, self.seek.max), 2)
        speed = f"{status.speed:g}"
        if speed in SPEEDS and self.speed.value != speed:
            self.speed.value = speed

    def quiet(self, now: float) -> str:
        """Why no state arrives: ``replay paused`` or ``replay ended`` while the replay's status
        is fresh and says so, else "" (``ControllerLink.quiet``)."""
        with self._lock:
            status, arrival = self.status, self._arrival
        if status is None or arrival is None or now - arrival >= STALE_AFTER:
            return ""
        return PAUSED if status.paused else ENDED if status.ended else ""

    def take_rewind(self, state: Any) -> bool:
        """True (once) when what the console drew is of another time: the replay's position
        jumped since the last call, or ``state`` is older than the last state seen while a
        replay is shown (a state in flight at the seek came first)."""
        stamp = None if state is None else state_stamp(state)
        with self._lock:
            jumped, self._jumped = self._jumped, False
            last = self._state_stamp
            if stamp is not None:
                self._state_stamp = stamp
        older = stamp is not None and last is not None and stamp < last
        return jumped or (older and self.active)

    # --- internals ----------------------------------------------------------------------------

    def _on_status(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, t.REPLAY_STATUS)
        if msg is None:
            log.warning("replay panel: status refused: %s", reason)
            return
        self._observe(msg)

    def _observe(self, status: Any) -> None:
        point = StatusPoint.of(status)
        with self._lock:
            verdict = classify(self._point, point)
            if verdict != LATE:  # a late one was built before the newest: nothing new
                self._jumped = self._jumped or verdict == JUMPED
                self._point = point
                self.status = status
                self._arrival = time.monotonic()

    def _set_active(self, active: bool) -> None:
        self.active = active
        self.folder.visible = active
        if not active:
            _set(self.marker, WAITING.format(robot=self.link.robot))

    def _send(self, action: str, value: float = 0.0) -> None:
        if self._client is None:
            return
        reply = self._client.send(action, value)
        if not reply.ok:
            log.warning("replay panel: %s refused: %s", action, reply.reason)
        elif reply.status is not None:
            self._observe(reply.status)

    def _toggle(self) -> None:
        status = self.status
        paused = status is not None and (status.paused or status.ended)
        self._send("play" if paused else "pause")

    def _on_speed(self, event: Any) -> None:
        if event.client is not None:  # the operator's choice, not this panel's own update
            self._send("speed", float(self.speed.value))

    def _on_seek(self, event: Any) -> None:
        if event.client is not None:
            self._seek_quiet_until = time.monotonic() + SEEK_QUIET
            self._send("seek", float(self.seek.value))


def _set(markdown: Any, content: str) -> None:
    if markdown.content != content:
        markdown.content = content

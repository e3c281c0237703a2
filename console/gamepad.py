"""A gamepad on the console machine (Linux joystick API, ``/dev/input/js*``) as a second joystick.

``GamepadReader`` reads ``struct js_event`` records (``u32 time [ms]; s16 value; u8 type;
u8 number``, 8 bytes; type 1 = button, 2 = axis, | 0x80 for the initial state) on its own
thread and keeps the newest value of every axis (-1 ... 1) and button. ``GamepadMapping`` turns
that into the same command the GUI sliders give: tool x, y [m/s], base v_x, v_y [m/s], yaw rate
[rad/s], and the deadman. ``GamepadDriver`` streams it while the deadman button is held (one
OperatorCommand per call, at the app's rate), puts a single ``enable = False`` command when the
deadman is released, the device goes away or the reader stops, and sends an E-stop on its
button's press.

The deadman counts on its press only: held when the console starts, or while commands are off
(``link.commands_off``, a replay is shown) and still held when they come back, it streams nothing
until it has been let go once. The E-stop request goes from a thread of its own (a query may take
up to its timeout; the app's loop does not wait) and is sent again while the button is held until
the controller accepts it.

Default layout (the Linux ``xpad`` driver's numbering of an Xbox-style pad): left stick = tool
(up = tool +x, left = tool +y), right stick = base (up = forward, left = left), LT / RT
(axes 2, 5) = yaw left / right, RB (button 5) = deadman, B (button 1) = E-stop.
"""

from __future__ import annotations

import glob
import logging
import os
import select
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

log = logging.getLogger(__name__)

EVENT = struct.Struct("<IhBB")  # struct js_event
JS_EVENT_BUTTON, JS_EVENT_AXIS, JS_EVENT_INIT = 0x01, 0x02, 0x80
AXIS_MAX = 32767.0
ESTOP_RETRY = 0.1  # [s] between E-stop requests while the button is held and none was accepted


def find_device(pattern: str = "/dev/input/js*") -> str | None:
    """The first joystick device on this machine, or None."""
    found = sorted(glob.glob(pattern))
    return found[0] if found else None


class Snapshot(NamedTuple):
    """The pad's state: axis values in [-1, 1] and pressed buttons, by number; ``connected``
    False once the device went away."""

    axes: dict[int, float]
    buttons: dict[int, bool]
    connected: bool


class GamepadReader:
    """Reads one joystick device on a thread.

    Args:
        path: the device (``/dev/input/js0``) or any file that yields js_event records.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        self.events = 0  # records read
        self._axes: dict[int, float] = {}
        self._buttons: dict[int, bool] = {}
        self._connected = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="console-gamepad", daemon=True)
        self.on_stop: list[Callable[[], None]] = []  # called once by stop(), before it stops

    def start(self) -> GamepadReader:
        """Opens the device and starts reading.

        Raises:
            OSError: the device cannot be opened.
        """
        self._fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        self._connected = True
        self._thread.start()
        return self

    def stop(self) -> None:
        """Runs the ``on_stop`` callbacks (once), then stops reading."""
        hooks, self.on_stop = self.on_stop, []
        for hook in hooks:
            hook()
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)

    def snapshot(self) -> Snapshot:
        with self._lock:
            return Snapshot(dict(self._axes), dict(self._buttons), self._connected)

    def feed(self, record: bytes) -> None:
        """Applies one 8-byte js_event record."""
        _, value, kind, number = EVENT.unpack(record)
        kind &= ~JS_EVENT_INIT
        with self._lock:
            if kind == JS_EVENT_AXIS:
                self._axes[number] = max(-1.0, min(1.0, value / AXIS_MAX))
            elif kind == JS_EVENT_BUTTON:
                self._buttons[number] = value != 0
            self.events += 1

    def _run(self) -> None:
        buf = b""
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([self._fd], [], [], 0.1)
                if not ready:
                    continue
                try:
                    data = os.read(self._fd, 64 * EVENT.size)
                except BlockingIOError:
                    continue
                except OSError as exc:  # ENODEV: unplugged
                    log.warning("gamepad %s: %s", self.path, exc)
                    break
                if not data:  # end of file: the device (or its feeder) is gone
                    break
                buf += data
                while len(buf) >= EVENT.size:
                    self.feed(buf[: EVENT.size])
                    buf = buf[EVENT.size :]
        finally:
            with self._lock:
                self._connected = False
            os.close(self._fd)


@dataclass(frozen=True, slots=True)
class GamepadMapping:
    """Axis and button numbers and full-deflection speeds.

    Attributes:
        tool_x, tool_y, base_x, base_y: (axis, sign): the command is sign × axis × its max.
        yaw_left, yaw_right: trigger axes (rest -1, pulled 1): yaw = max × (right − left) / 2
            mapped so that left is +ω.
        deadman: the button that must be held.
        estop: the button that sends an E-stop.
        deadzone: axis values below this count as 0 (stick drift) [-].
        tool_max, base_max, yaw_max: full-deflection speeds [m/s], [m/s], [rad/s] (the
            GUI sliders' ranges).
    """

    tool_x: tuple[int, float] = (1, -1.0)
    tool_y: tuple[int, float] = (0, -1.0)
    base_x: tuple[int, float] = (4, -1.0)
    base_y: tuple[int, float] = (3, -1.0)
    yaw_left: int = 2
    yaw_right: int = 5
    deadman: int = 5
    estop: int = 1
    deadzone: float = 0.08
    tool_max: float = 0.1
    base_max: float = 0.2
    yaw_max: float = 0.3


class PadCommand(NamedTuple):
    """What the pad asks for: tool (x, y) [m/s], base (v_x, v_y [m/s], ω [rad/s]), deadman held,
    E-stop button pressed."""

    tool: tuple[float, float]
    base: tuple[float, float, float]
    enable: bool
    estop: bool


def pad_command(snap: Snapshot, m: GamepadMapping) -> PadCommand:
    """The command of one snapshot (zero speeds unless the deadman is held and connected)."""

    def axis(spec: tuple[int, float], full: float) -> float:
        value = spec[1] * snap.axes.get(spec[0], 0.0)
        return 0.0 if abs(value) < m.deadzone else full * value

    def trigger(number: int) -> float:  # -1 at rest (or never moved) ... 1 pulled -> 0 ... 1
        return (snap.axes.get(number, -1.0) + 1.0) / 2.0

    estop = snap.buttons.get(m.estop, False)
    enable = snap.connected and snap.buttons.get(m.deadman, False)
    if not enable:
        return PadCommand((0.0, 0.0), (0.0, 0.0, 0.0), False, estop)
    yaw = m.yaw_max * (trigger(m.yaw_left) - trigger(m.yaw_right))
    return PadCommand(
        (axis(m.tool_x, m.tool_max), axis(m.tool_y, m.tool_max)),
        (axis(m.base_x, m.base_max), axis(m.base_y, m.base_max), yaw),
        True,
        estop,
    )


class OperatorSink(Protocol):
    """Where pad commands go (``console.link.ControllerLink``); ``commands_off`` is non-empty
    while commands are refused (a replay is shown)."""

    commands_off: str

    def send_operator(
        self, tool_xy: tuple[float, float], base: tuple[float, float, float], enable: bool
    ) -> None: ...

    def mode(self, request: str, timeout: float = ...) -> Any: ...


RELEASE = PadCommand((0.0, 0.0), (0.0, 0.0, 0.0), False, False)


class GamepadDriver:
    """Streams pad commands to a link, one per ``tick`` call.

    Args:
        reader: the pad; stopping it (``reader.stop()``) closes this driver too.
        link: where commands go.
        mapping: the layout.
    """

    def __init__(
        self, reader: GamepadReader, link: OperatorSink, mapping: GamepadMapping | None = None
    ) -> None:
        self.reader = reader
        self.link = link
        self.mapping = mapping or GamepadMapping()
        self.enabled = False  # streaming at the last tick
        self.estops_accepted = 0  # E-stop requests the controller accepted
        self._armed = False  # the deadman was seen up since the start / commands_off changed
        self._commands_off = link.commands_off
        self._estop_held = False
        self._estop_pressed = threading.Event()  # a press the E-stop thread has not taken yet
        self._estop_busy = threading.Event()  # the E-stop thread is sending or retrying
        self._estop_thread: threading.Thread | None = None
        self._closed = threading.Event()
        reader.on_stop.append(self.close)

    @property
    def estop_retrying(self) -> bool:
        """An E-stop press is being sent (or sent again) and was not accepted yet."""
        return self._estop_pressed.is_set() or self._estop_busy.is_set()

    def tick(self) -> PadCommand:
        """Sends this tick's command: streaming while the deadman is held (after a release, see
        the module), one release command when it is let go (or the pad disappears, or commands
        go off), an E-stop on the button's press. Returns the command streamed (``RELEASE``
        when none was)."""
        cmd = pad_command(self.reader.snapshot(), self.mapping)
        if cmd.estop and not self._estop_held:
            self._request_estop()
        self._estop_held = cmd.estop
        off = self.link.commands_off
        if off != self._commands_off:  # a replay began or ended: the deadman must be let go
            self._commands_off = off
            self._armed = False
        if not cmd.enable:
            self._armed = True
        streaming = cmd.enable and self._armed and not off and not self._closed.is_set()
        if streaming:
            self.link.send_operator(cmd.tool, cmd.base, enable=True)
        elif self.enabled:
            self.link.send_operator(RELEASE.tool, RELEASE.base, enable=False)
        self.enabled = streaming
        return cmd if streaming else RELEASE._replace(estop=cmd.estop)

    def close(self) -> None:
        """Puts one release command if the deadman was streaming and ends the E-stop thread
        (its request in flight, if any, still completes)."""
        if self._closed.is_set():
            return
        self._closed.set()
        if self.enabled:
            self.link.send_operator(RELEASE.tool, RELEASE.base, enable=False)
            self.enabled = False

    def _request_estop(self) -> None:
        self._estop_pressed.set()
        if self._estop_thread is None or not self._estop_thread.is_alive():
            self._estop_thread = threading.Thread(
                target=self._estop_loop, name="console-gamepad-estop", daemon=True
            )
            self._estop_thread.start()

    def _estop_loop(self) -> None:
        while not self._closed.is_set():
            if not self._estop_pressed.wait(0.2):
                continue
            self._estop_busy.set()
            self._estop_pressed.clear()
            try:
                while True:
                    reply = self.link.mode("estop")
                    if getattr(reply, "ok", False):
                        self.estops_accepted += 1
                        break
                    reason = getattr(reply, "reason", "no reply")
                    log.warning("gamepad: E-stop not accepted: %s", reason)
                    if not self._estop_button() or self._closed.wait(ESTOP_RETRY):
                        break
            finally:
                self._estop_busy.clear()

    def _estop_button(self) -> bool:
        snap = self.reader.snapshot()
        return snap.connected and snap.buttons.get(self.mapping.estop, False)

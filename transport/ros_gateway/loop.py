"""The control loop on the real robot: taring zeroes the UR's own F/T sensor first."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from controller.loop import ControlLoop
from controller.modes import IN_CONTACT, Mode
from transport.ros_gateway.robot import RosRobot


class RosControlLoop(ControlLoop):
    """A ``ControlLoop`` whose tare first zeroes the UR's F/T sensor through the driver's
    ``zero_ftsensor`` service, then captures the software bias (tool weight) as usual.

    Attributes:
        on_event: called with (text, level) for the outcome of the sensor zeroing.
    """

    on_event: Callable[[str, str], None] | None = None

    def submit_tare(self, samples: int | None = None) -> None:
        """Zeroes the sensor on the robot (in a thread), then tares over ``samples`` ticks
        (None: ``ControlLoop.submit_tare``'s default)."""
        robot = self.robot
        args = () if samples is None else (samples,)
        if not isinstance(robot, RosRobot):
            super().submit_tare(*args)
            return
        mode = self.state.modes.mode
        if mode in IN_CONTACT or mode in (Mode.HOLD, Mode.APPROACH):
            # Zeroing the UR's sensor now would take the contact force in as its zero.
            if self.on_event is not None:
                self.on_event(f"tare refused: the tool is in {mode.value}; retract first", "warn")
            return
        self.hold_approach()  # an approach asked for during the zeroing waits as well

        def run() -> None:
            ok, message = robot.zero_ftsensor()
            if self.on_event is not None:
                text = f"zero_ftsensor: {'done' if ok else 'failed'}" + (
                    f" ({message})" if message else ""
                )
                self.on_event(text, "info" if ok else "warn")
            time.sleep(0.02)  # let a zeroed reading arrive
            ControlLoop.submit_tare(self, *args)

        threading.Thread(target=run, name="ros-zero-ftsensor", daemon=True).start()

"""Taring the F/T sensor: its bias as the mean of readings, each against the tool's weight at its
own orientation.

The rules, all here:

- a tare averages ``tare_readings`` readings (1000 = 2 s at 500 Hz), one per tick; each force
  axis keeps σ/√N of the sensor's noise in the bias, and that error reaches the contact torques
  through the tool's 0.16 m lever: with the UR5e's σ ≈ 1.75 N, 250 readings leave 0.018 N·m
  (≈ 0.8° of tilt for the dome pad at 25 N), 1000 half that;
- it is refused near the surface (a mode of ``NEAR_SURFACE``: the reading holds a contact force,
  not just the bias), and when its readings pressed like a contact (``Tare.check_press``);
- an approach asked for meanwhile waits for it, and is dropped if it is refused; a stop, E-stop
  or retract drops the approaches waiting;
- a tare asked for during a tare restarts it;
- the new bias restarts the force and torque filters and the drift observer (``with_bias``).
"""

from __future__ import annotations

import numpy as np

from controller.bias_observer import BiasObserverState
from controller.configuration import RobotModel
from controller.errors import TareRefused
from controller.modes import NEAR_SURFACE, Request
from controller.params import ControllerParams
from controller.robot_io import Feedback
from controller.tracker_state import TrackerState
from controller.wrench import tool_gravity_wrench

# Requests that cancel an approach still waiting for its tare.
_CANCELS_APPROACH = frozenset({Request.STOP, Request.ESTOP, Request.RETRACT})


class Tare:
    """The tare in progress and the approaches waiting for it; ``controller.loop.ControlLoop``
    owns one and feeds it a reading per tick.

    Not thread-safe: the loop calls it from its tick (``hold`` under the loop's lock).

    Attributes:
        robot: the kinematic model (the tool's weight and the flange's orientation).
        params: the law's parameters in force (``tare_readings``, ``contact.contact_force``);
            the loop replaces them with the tracker's.
    """

    def __init__(self, robot: RobotModel, params: ControllerParams) -> None:
        self.robot = robot
        self.params = params
        self._sum: np.ndarray | None = None  # running sum of per-reading biases; None: no tare
        self._count = 0
        self._press: list[float] = []  # filtered pressing force of each reading
        self._samples = 0  # readings this tare averages
        self._hold = False  # a tare is about to be asked for: hold approaches
        self._held: list[Request] = []  # approach requests waiting for the tare to finish

    @property
    def running(self) -> bool:
        """A tare is collecting readings."""
        return self._sum is not None

    @property
    def taring(self) -> bool:
        """A tare is running or about to be asked for: approaches wait."""
        return self._sum is not None or self._hold

    def hold(self) -> None:
        """Holds approaches from now until the next tare completes (or is refused)."""
        self._hold = True

    def start(self, samples: int | None) -> None:
        """Starts a tare over ``samples`` readings (None: ``params.tare_readings``), dropping one
        in progress."""
        self._sum = np.zeros(6)
        self._count = 0
        self._press = []
        self._samples = self.params.tare_readings if samples is None else samples

    def gate(self, requests: tuple[Request, ...], events: list[str]) -> tuple[Request, ...]:
        """Requests in their order: an approach waits while a tare runs (or is about to), a
        stop, E-stop or retract drops the approaches waiting; held ones go once the tare is
        done."""
        if not requests and not self._held:
            return requests
        out: list[Request] = []
        if not self.taring:
            out, self._held = list(self._held), []
        for r in requests:
            if r is Request.APPROACH and self.taring:
                if not self._held:
                    events.append("approach waits for the tare to finish")
                self._held.append(r)
            else:
                if r in _CANCELS_APPROACH:
                    self._held = []
                    out = [q for q in out if q is not Request.APPROACH]
                out.append(r)
        return tuple(out)

    def collect(self, state: TrackerState, feedback: Feedback, events: list[str]) -> TrackerState:
        """Adds this tick's reading to the running tare (one pinocchio call per tick, so no
        tick pays for all); after the last one, the state with the new bias. A refusal ends the
        tare with an event and leaves the state as it was."""
        assert self._sum is not None
        try:
            self._sum += self.reading_bias(state, feedback)
        except TareRefused as exc:
            self._refuse(str(exc), events)
            return state
        self._count += 1
        self._press.append(state.press_filtered)
        if self._count < self._samples:
            return state
        bias = self._sum / self._count
        self._sum = None
        self._hold = False
        try:
            self.check_press(np.asarray(self._press))
        except TareRefused as exc:
            self._refuse(str(exc), events)
            return state
        events.append(
            f"tare: sensor bias captured over {self._count} readings "
            f"(force {bias[0]:+.2f} {bias[1]:+.2f} {bias[2]:+.2f} N)"
        )
        return with_bias(state, bias)

    def reading_bias(self, state: TrackerState, feedback: Feedback) -> np.ndarray:
        """One reading's bias: the reading minus the tool's weight at its orientation, (6,).

        Raises:
            TareRefused: in a mode near the surface, where the reading holds the contact force.
        """
        if state.modes.mode in NEAR_SURFACE:
            raise TareRefused("tare refused: the tool is in contact; retract first")
        cfg = feedback.kinematics  # computed with the reading, or here:
        if cfg is None:
            cfg = self.robot.configuration(feedback.q())
        return feedback.wrench_sensor - tool_gravity_wrench(cfg.R_odom_flange, self.robot.tool)

    def check_press(self, press: np.ndarray) -> None:
        """Refuses a tare whose readings pressed like a contact. ``press``: the filtered
        pressing force of each reading [N], computed with the bias in force before the tare.

        Two signs of a contact: the average above ``contact.contact_force`` (the tool resting on
        the surface, read with a bias that is already known, or unknown but smaller than that
        threshold, as a UR5e's ±4 N is against the default 8 N), or readings that stray from
        their own average by more than it (a touch during the tare; the UR5e's noise after the
        30 Hz filter strays by ~0.8 N σ).

        Raises:
            TareRefused: either sign.
        """
        if press.size == 0:
            return
        mean = float(press.mean())
        limit = self.params.contact.contact_force
        if mean > limit:
            raise TareRefused(
                f"tare refused: the tool pressed {mean:.1f} N on average, as in contact; "
                "retract first"
            )
        spread = float(np.abs(press - mean).max())
        if spread > limit:
            raise TareRefused(
                f"tare refused: the force changed by {spread:.1f} N during the tare, as in a "
                "touch; keep the tool free and still"
            )

    def _refuse(self, reason: str, events: list[str]) -> None:
        self._sum = None
        self._hold = False
        events.append(reason)
        if self._held:
            self._held = []
            events.append("approach dropped: the tare it waited for was refused")


def with_bias(state: TrackerState, bias: np.ndarray) -> TrackerState:
    """The state with a new F/T bias (6,), the force and torque filters restarted from zero
    (they hold readings with the old bias) and the drift observer restarted (the drift is
    counted from a tare)."""
    return state._replace(
        bias=np.asarray(bias, dtype=float),
        press_filtered=0.0,
        torque_xy=(0.0, 0.0, 0.0, 0.0),
        drift=BiasObserverState(),
    )


__all__ = ["Tare", "with_bias"]

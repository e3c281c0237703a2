"""The F/T tare rules of the surface tracker: the bias as the mean of readings, each against the
tool's weight at its orientation, refused when the tool presses or touches during the tare."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controller.bias_observer import BiasObserverState
from controller.configuration import RobotModel
from controller.errors import TareRefused
from controller.modes import IN_CONTACT, Mode
from controller.params import ControllerParams
from controller.robot_io import Feedback
from controller.tracker_state import TrackerState
from controller.wrench import tare


class TareRules:
    """``controller.tracker.SurfaceTracker``'s state changes for a tare (its ``params`` and
    ``robot``)."""

    params: ControllerParams
    robot: RobotModel

    def tare(self, state: TrackerState, feedbacks: Sequence[Feedback]) -> TrackerState:
        """Captures the F/T bias as the mean over readings (the sensor's noise would otherwise
        land in the bias), each against the tool's weight at its own orientation.

        Raises:
            TareRefused: in contact, or with no reading.
        """
        if not feedbacks:
            raise TareRefused("tare refused: no sensor reading to average")
        samples = [self.tare_sample(state, fb) for fb in feedbacks]
        self.check_tare_press(np.array((state.press_filtered,)))
        return self.with_bias(state, np.mean(samples, axis=0))

    def tare_sample(self, state: TrackerState, feedback: Feedback) -> np.ndarray:
        """One reading's bias: the reading minus the tool's weight at its orientation, (6,).

        Raises:
            TareRefused: in a mode that presses (or approaches) the surface.
        """
        in_contact = state.modes.mode in IN_CONTACT or state.modes.mode in (
            Mode.HOLD,
            Mode.APPROACH,
        )
        cfg = feedback.kinematics  # computed with the reading, or here:
        if cfg is None:
            cfg = self.robot.configuration(feedback.q())
        return tare(feedback.wrench_sensor, cfg.R_odom_flange, self.robot.tool, in_contact)

    def check_tare_press(self, press: np.ndarray) -> None:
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

    def with_bias(self, state: TrackerState, bias: np.ndarray) -> TrackerState:
        """The state with a new F/T bias (6,), the force and torque filters restarted from zero
        (they hold readings with the old bias) and the drift observer restarted (the drift is
        counted from a tare)."""
        return state._replace(
            bias=np.asarray(bias, dtype=float),
            press_filtered=0.0,
            torque_xy=(0.0, 0.0, 0.0, 0.0),
            drift=BiasObserverState(),
        )

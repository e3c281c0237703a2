"""The tracker's first stage: what the F/T sensor says about the contact, each tick.

The wrench chain (``controller.wrench``) gives the external wrench at the contact point; its
pressing force is low-passed; the contact torques, corrected by the observed lateral force drift
(``controller.bias_observer``), go through the torque filter that eq. (8) runs on; and in contact
the drift observer learns from the raw wrench and the measured sliding.
"""

from __future__ import annotations

import math

from controller.alignment import lowpass_coefficient
from controller.bias_observer import BiasObserverState, observe, torque_correction
from controller.configuration import Configuration, RobotModel
from controller.params import ControllerParams
from controller.robot_io import Feedback
from controller.tracker_state import TrackerState
from controller.wrench import IDENTITY, ContactWrench, contact_wrench

TorqueFilter = tuple[float, float, float, float]  # τ_x, τ_y after the first stage, the second
NO_DRIFT = BiasObserverState()


class ContactSensing:
    """The filters' coefficients and the drift observer's switch for one parameter set.

    Attributes:
        torque_lowpass: the coefficient of each torque filter stage (the curvature feed-forward
            filters its own signals with it too).
        observe_drift: the drift observer runs (enabled, and its geometry holds: a dome pad
            coaxial with the flange).
    """

    def __init__(self, params: ControllerParams, robot: RobotModel) -> None:
        self.params = params
        self.robot = robot
        self.torque_lowpass = lowpass_coefficient(params.alignment.torque_cutoff_hz, params.dt)
        self._force_lowpass = lowpass_coefficient(params.force_cutoff_hz, params.dt)
        self._drift_forget = 1.0 - params.dt / params.bias_observer.memory_s
        self.observe_drift = params.bias_observer.enabled and robot.R_flange_contact is IDENTITY

    def sense(
        self, state: TrackerState, feedback: Feedback, cfg: Configuration
    ) -> tuple[ContactWrench, float, TorqueFilter]:
        """The contact wrench, the filtered pressing force [N] and the torque filter's stages.

        The torque filter has two first-order stages (a critically damped second order): the
        arm and tool have a mode near 20 Hz that a single stage lets into the alignment loop.
        """
        robot = self.robot
        cw = contact_wrench(
            feedback.wrench_sensor,
            state.bias,
            cfg.R_odom_flange,
            robot.R_flange_contact,
            robot.tool,
        )
        press = state.press_filtered + self._force_lowpass * (cw.press_force - state.press_filtered)
        a = self.torque_lowpass
        x1, y1, tau_x, tau_y = state.torque_xy
        raw_tx, raw_ty = float(cw.wrench_contact[3]), float(cw.wrench_contact[4])
        if self.observe_drift:
            lever = cw.contact_point[2]  # sensor to the compressed pad tip, along the axis
            c_x, c_y = torque_correction(state.drift, lever)
            raw_tx, raw_ty = raw_tx - c_x, raw_ty - c_y
        x1 += a * (raw_tx - x1)
        y1 += a * (raw_ty - y1)
        tau_x += a * (x1 - tau_x)
        tau_y += a * (y1 - tau_y)
        return cw, press, (x1, y1, tau_x, tau_y)

    def drift(
        self,
        state: TrackerState,
        in_contact: bool,
        cw: ContactWrench,
        press: float,
        measured: list[float] | None,
    ) -> BiasObserverState:
        """The drift observer's next state: it learns in contact while pressing, from the raw
        wrench and the ``measured`` twist of the contact point (tool frame, 6 floats); switched
        off, it keeps no estimate (one kept would be stale when back on)."""
        if not self.observe_drift:
            return NO_DRIFT
        p = self.params
        if not (in_contact and press > p.contact.contact_force):
            return state.drift
        assert measured is not None
        return observe(
            state.drift,
            cw.wrench_contact,
            measured[0],
            measured[1],
            press,
            cw.contact_point[2],
            self.robot.tool.pad_radius,
            self._drift_forget,
            p.dt,
            p.bias_observer,
        )

    def tilt(self, torque_xy: TorqueFilter, press: float) -> float:
        """Tilt estimate [rad] from the filtered contact torques: a dome of radius R pressed
        with F at a tilt θ feels |τ| = R F sin θ about its contact point (0 when not pressing)."""
        lever = self.robot.tool.pad_radius * press
        if press <= self.params.contact.contact_force or lever <= 0.0:
            return 0.0
        return math.asin(min(1.0, math.hypot(torque_xy[2], torque_xy[3]) / lever))


__all__ = ["NO_DRIFT", "ContactSensing", "TorqueFilter"]

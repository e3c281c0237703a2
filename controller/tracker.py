"""The surface tracker: the paper's whole control law, one pure ``step`` per control period.

Per tick: the wrench chain gives the pressing force and contact torques; the mode machine
advances; the hybrid task fills the tool-frame twist (x, y from the operator or a trajectory,
z from the admittance, φ_x, φ_y from the torque alignment, φ_z held); the operator's base command
is shaped; the weighted damped least-squares solve turns both into joint rates, with the base
command in the null space.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from controller.admittance import admittance_step
from controller.alignment import alignment_rates_xy, lowpass_coefficient, scheduled_gain
from controller.base_shaping import shape_base_command
from controller.bias_observer import BiasObserverState, observe, torque_correction
from controller.configuration import RobotModel
from controller.curvature import CurvatureState, curvature_update, feedforward_rates
from controller.dexterity import Dexterity, assist_base_command, dexterity
from controller.hybrid_task import odometry_correction, ramp_vector
from controller.joint_limits import inner_bounds, limit_weights, speed_scale
from controller.manipulability import manipulability_gradient
from controller.modes import IN_CONTACT, Fault, Mode, Request, advance
from controller.operator_input import accept_operator
from controller.params import ControllerParams
from controller.redundancy import build_problem, free_columns, solve
from controller.robot_io import Command, Feedback, OperatorInput
from controller.scalar import clamp
from controller.tare_rules import TareRules
from controller.tracker_state import Diagnostics, StepResult, TrackerState
from controller.trajectory import Trajectory
from controller.wrench import IDENTITY, contact_wrench

_NEAR_SURFACE = frozenset({Mode.APPROACH, Mode.TELEOP, Mode.AUTO, Mode.HOLD})
_ZERO2 = np.zeros(2)
_ZERO3 = np.zeros(3)
_ZERO6 = np.zeros(6)
_NO_CURVATURE = CurvatureState()
_NO_DRIFT = BiasObserverState()
for _a in (_ZERO2, _ZERO3, _ZERO6):
    _a.flags.writeable = False


class SurfaceTracker(TareRules):
    """The control law with its parameters; ``step`` is pure in the state it is given."""

    def __init__(self, params: ControllerParams | None = None, robot: RobotModel | None = None):
        self.params = params or ControllerParams()
        self.robot = robot or RobotModel()
        self._w = np.asarray(self.params.weights, dtype=float)
        self._free = free_columns(self._w)
        self._unit_free = bool(np.all(self._w[self._free] == 1.0))
        self._lowpass = lowpass_coefficient(self.params.alignment.torque_cutoff_hz, self.params.dt)
        self._force_lowpass = lowpass_coefficient(self.params.force_cutoff_hz, self.params.dt)
        self._forget = 1.0 - self.params.dt / self.params.alignment.curvature_memory_s
        self._drift_forget = 1.0 - self.params.dt / self.params.bias_observer.memory_s
        limits = self.robot.limits
        self._inner_bounds = inner_bounds(limits.lower, limits.upper, self.params.joint_limits)
        # The drift observer's geometry holds for a dome pad coaxial with the flange.
        self._observe_drift = (
            self.params.bias_observer.enabled and self.robot.R_flange_contact is IDENTITY
        )

    def with_params(self, params: ControllerParams) -> SurfaceTracker:
        return SurfaceTracker(params, self.robot)

    # --- state changes outside the tick -------------------------------------------------------

    def set_trajectory(self, state: TrackerState, trajectory: Trajectory | None) -> TrackerState:
        """Chooses the automatic-mode trajectory; it starts from where the tool is on entry."""
        return state._replace(trajectory=trajectory, traj_time=0.0)

    # --- the tick -----------------------------------------------------------------------------

    def step(
        self,
        state: TrackerState,
        feedback: Feedback,
        operator: OperatorInput | None = None,
        requests: tuple[Request, ...] = (),
    ) -> tuple[TrackerState, StepResult]:
        """One control period: feedback in, command and diagnostics out."""
        p, dt, t = self.params, self.params.dt, feedback.stamp
        cfg = feedback.kinematics
        if cfg is None:
            cfg = self.robot.configuration(feedback.q())
        R_odom_contact = cfg.R_odom_contact
        cw = contact_wrench(
            feedback.wrench_sensor,
            state.bias,
            cfg.R_odom_flange,
            self.robot.R_flange_contact,
            self.robot.tool,
        )
        press = state.press_filtered + self._force_lowpass * (cw.press_force - state.press_filtered)
        events: list[str] = []
        flags: list[str] = []

        op, refused = accept_operator(state.operator, operator, state.operator_refused)
        stale = t - op.stamp > p.operator_timeout
        if stale:
            flags.append("stale_input")

        # Torque low-pass, two first-order stages (a critically damped second order): the arm and
        # tool have a mode near 20 Hz that a single stage lets into the alignment loop.
        a = self._lowpass
        x1, y1, tau_x, tau_y = state.torque_xy
        drift = state.drift
        raw_tx, raw_ty = float(cw.wrench_contact[3]), float(cw.wrench_contact[4])
        if self._observe_drift:
            lever = cw.contact_point[2]  # sensor to the compressed pad tip, along the axis
            c_x, c_y = torque_correction(drift, lever)
            raw_tx, raw_ty = raw_tx - c_x, raw_ty - c_y
        x1 += a * (raw_tx - x1)
        y1 += a * (raw_ty - y1)
        tau_x += a * (x1 - tau_x)
        tau_y += a * (y1 - tau_y)
        traj = state.trajectory
        traj_done = traj is not None and state.traj_time >= traj.duration
        modes, mode_events = advance(
            state.modes, requests, press, t, abs(state.axial_speed) * dt, traj_done, p.contact
        )
        events.extend(mode_events)
        previous_mode, mode = state.modes.mode, modes.mode
        traj_time, traj_rate, progress = state.traj_time, state.traj_rate, 0.0
        if mode is Mode.AUTO and previous_mode is not Mode.AUTO:
            if traj is None:
                events.append("automatic mode refused: no trajectory set; teleop")
                modes = replace(modes, mode=Mode.TELEOP, contact_mode=Mode.TELEOP)
                mode = Mode.TELEOP
            else:
                traj_time, traj_rate = 0.0, 1.0
                events.append(f"trajectory started ({traj.length:.2f} m, {traj.duration:.1f} s)")
        if modes.fault is not Fault.NONE and mode is not Mode.STOPPED:
            flags.append("force_limit")

        if mode is Mode.STOPPED:
            return self._stopped(
                state, modes, op, refused, cw, press, (x1, y1, tau_x, tau_y), events, flags
            )

        # Hybrid force/position task, tool frame: [x, y, z, φx, φy, φz].
        in_contact = mode in IN_CONTACT
        z_dot, v_z, w_x, w_y, gain = state.z_dot, 0.0, 0.0, 0.0, 0.0
        xy_target = _ZERO2
        if mode is Mode.APPROACH:
            v_z = p.contact.approach_speed
        elif mode is Mode.RETRACT:
            v_z = -p.contact.retract_speed
        elif in_contact:
            if previous_mode not in IN_CONTACT:
                z_dot = state.axial_speed  # continue the approach speed: no jump at contact
            z_dot = admittance_step(z_dot, press, p.force_setpoint, p.admittance, dt)
            if press < p.contact.loss_force:
                # Nothing felt: come back in no faster than an approach, never at admittance speed.
                z_dot = min(z_dot, p.contact.approach_speed)
            v_z = z_dot
            if mode is Mode.AUTO and traj is not None:
                target_rate = 0.0 if stale else 1.0
                traj_rate += clamp(target_rate - traj_rate, -dt / 0.3, dt / 0.3)
                sample = traj.sample(min(traj_time, traj.duration))
                xy_target = sample.velocity * traj_rate
                progress = sample.progress
                traj_time += traj_rate * dt
            elif not stale:
                xy_target = op.tool_velocity
        if not in_contact:
            z_dot = 0.0
        tool_xy = ramp_vector(state.tool_xy, xy_target, p.tool_acceleration * dt, p.tool_max_speed)
        v_x, v_y = float(tool_xy[0]), float(tool_xy[1])
        curvature = state.curvature
        # The contact point's measured twist, tool frame (the surface is still), 6 floats.
        measured: list[float] | None = None
        if in_contact and (p.alignment.feedforward or self._observe_drift):
            qd_measured = np.concatenate((feedback.base_velocity, feedback.qd_arm))
            measured = (cfg.J_tool @ qd_measured).tolist()
        if in_contact:
            al = p.alignment
            gain = scheduled_gain(math.hypot(v_x, v_y), al)
            w_x, w_y = alignment_rates_xy(tau_x, tau_y, gain, al)
            if al.feedforward:
                f_x, f_y = feedforward_rates(curvature, v_x, v_y)
                w_x = clamp(w_x + f_x, -al.max_rate, al.max_rate)
                w_y = clamp(w_y + f_y, -al.max_rate, al.max_rate)
                pressing = press > p.contact.contact_force
                # Learned from what the tool did, not what it was told (speed limits, damping,
                # the odometry correction and the base's slip all sit in between).
                assert measured is not None
                curvature = curvature_update(
                    curvature,
                    measured[0],
                    measured[1],
                    measured[3],
                    measured[4],
                    (tau_x - state.torque_xy[2]) / dt,
                    (tau_y - state.torque_xy[3]) / dt,
                    self.robot.tool.pad_radius * press if pressing else 0.0,
                    a,
                    self._forget,
                    al.feedforward_min_speed,
                    al.curvature_max,
                )
        elif curvature is not _NO_CURVATURE:
            curvature = _NO_CURVATURE  # a new contact may be on another surface
        if not self._observe_drift and drift is not _NO_DRIFT:
            drift = _NO_DRIFT  # switched off: an estimate kept would be stale when back on
        if in_contact and self._observe_drift and press > p.contact.contact_force:
            assert measured is not None
            drift = observe(
                drift,
                cw.wrench_contact,
                measured[0],
                measured[1],
                press,
                lever,
                self.robot.tool.pad_radius,
                self._drift_forget,
                dt,
                p.bias_observer,
            )

        # Dexterity assistant, every few ticks (held in between).
        dex, dex_due = state.dexterity, state.dexterity_due - 1
        if dex_due <= 0:
            limits = self.robot.limits
            dex = dexterity(
                self.robot.arm_reach,
                cfg.q,
                cfg.T_odom_contact[:3, 3],
                limits.lower,
                limits.upper,
                p.dexterity,
            )
            dex_due = p.dexterity.every

        # Base: the operator's command, shaped (13)-(15), carried by the null space (10).
        J_tool = cfg.J_tool  # (6, 9)
        base_target = _ZERO3 if stale else op.base_velocity
        if in_contact and not stale:
            assisted = assist_base_command(base_target, dex, p.dexterity)
            if assisted is not base_target:
                flags.append("dexterity_assist")
                base_target = assisted
        shaped = shape_base_command(
            base_target, state.base_cmd, J_tool[2, :3], p.base, dt, mode in _NEAR_SURFACE
        )
        if shaped.saturated:
            flags.append("base_saturated")
        if shaped.normal_scale < 1.0:
            flags.append("base_scaled")
        if shaped.acceleration_limited:
            flags.append("base_accel_limited")

        p_ref = None
        if in_contact:
            correction, p_ref = odometry_correction(
                state.p_ref if previous_mode in IN_CONTACT else None,
                cfg.T_odom_contact[:3, 3],
                R_odom_contact,
                tool_xy,
                J_tool[:2, :3],
                feedback.base_velocity - shaped.velocity,
                p,
            )
            c_x, c_y = correction
            rd = np.array((v_x + c_x, v_y + c_y, v_z, w_x, w_y, 0.0))
        else:
            rd = np.array((v_x, v_y, v_z, w_x, w_y, 0.0))

        factors, near = limit_weights(
            feedback.q_arm,
            state.qd_arm,
            self.robot.limits.lower,
            self.robot.limits.upper,
            p.joint_limits,
            self._inner_bounds,
        )
        w = self._w
        free: slice | np.ndarray | None = self._free
        if factors is not None:
            w = w.copy()
            w[3:] *= factors
            free = None  # a raised weight may block a joint: let the solver look
            flags.append("joint_near_limit")
        if p.task_dims == 5:
            sd = np.concatenate(
                (
                    shaped.velocity,
                    p.manipulability_gain * manipulability_gradient(self.robot, feedback.q()),
                )
            )
            J_task, rd_task = J_tool[:5], rd[:5]
        else:
            sd = np.concatenate((shaped.velocity, _ZERO6))
            J_task, rd_task = J_tool, rd
        unit = free is self._free and self._unit_free
        # The arm's Gram eigendecomposition may have come with the reading's kinematics: the
        # one the solve needs when the base is blocked (free = the arm) at unit weights.
        arm_only = isinstance(free, slice) and unit and J_task is J_tool
        gram = cfg.arm_gram if arm_only else None
        problem = build_problem(
            J_task, w, rd_task, sd, p.damping, p.null_space_gain, free, unit, gram
        )
        qd = solve(problem)
        if problem.damped:
            flags.extend(("damping_active", "near_singularity"))
        qd_arm = qd[3:]
        scale = speed_scale(qd_arm, self.robot.limits.velocity)
        if scale < 1.0:
            flags.append("arm_speed_limited")
            qd_arm = qd_arm * scale
        manip = _manipulability(problem, J_tool)
        if manip < p.manipulability_warn:
            flags.append("workspace_edge")
        if modes.loss_since is not None:
            flags.append("contact_lost")

        twist = np.array((v_x, v_y, v_z, w_x, w_y, 0.0))
        command = Command(qd_arm=qd_arm, base_velocity=qd[:3])
        new_state = TrackerState(
            modes=modes,
            z_dot=z_dot,
            press_filtered=press,
            axial_speed=v_z,
            torque_xy=(x1, y1, tau_x, tau_y),
            tool_xy=tool_xy,
            base_cmd=shaped.velocity,
            qd_arm=qd_arm,
            bias=state.bias,
            operator=op,
            operator_refused=refused,
            trajectory=traj,
            traj_time=traj_time,
            traj_rate=traj_rate,
            p_ref=p_ref,
            dexterity=dex,
            dexterity_due=dex_due,
            curvature=curvature,
            drift=drift,
        )
        diag = Diagnostics(
            press_force=press,
            force_error=p.force_setpoint - press,
            wrench_contact=cw.wrench_contact,
            tilt_estimate=self._tilt(tau_x, tau_y, press),
            tool_twist=twist,
            lambda_=math.sqrt(problem.lambda_sq),
            sigma_min=problem.sigma_min,
            manipulability=manip,
            base_normal_scale=shaped.normal_scale,
            induced_normal_speed=shaped.induced_normal_speed,
            arm_speed_scale=scale,
            alignment_gain=gain,
            trajectory_progress=progress,
            flags=frozenset(flags),
            reach_margin=dex.reach_margin,
            joint_limit_margin=dex.joint_limit_margin,
            dexterity_direction=dex.direction,
            dexterity_magnitude=dex.magnitude,
            force_drift=(drift.b_x, drift.b_y),
        )
        return new_state, StepResult(command, mode, modes.fault.value, tuple(events), diag)

    def _tilt(self, tau_x: float, tau_y: float, press: float) -> float:
        """Tilt estimate [rad] from the filtered contact torques: a dome of radius R pressed
        with F at a tilt θ feels |τ| = R F sin θ about its contact point (0 when not pressing)."""
        lever = self.robot.tool.pad_radius * press
        if press <= self.params.contact.contact_force or lever <= 0.0:
            return 0.0
        return math.asin(min(1.0, math.hypot(tau_x, tau_y) / lever))

    def _stopped(self, state, modes, op, refused, cw, press, torque_xy, events, flags):  # noqa: ANN001
        """Stopped (E-stop or after a fault): zero command at once, no ramp."""
        new_state = state._replace(
            modes=modes,
            z_dot=0.0,
            press_filtered=press,
            axial_speed=0.0,
            torque_xy=torque_xy,
            tool_xy=np.zeros(2),
            base_cmd=np.zeros(3),
            qd_arm=np.zeros(6),
            operator=op,
            operator_refused=refused,
            traj_rate=0.0,
            p_ref=None,
            dexterity=Dexterity.unknown(),
            dexterity_due=0,
        )
        diag = Diagnostics(
            press_force=press,
            force_error=self.params.force_setpoint - press,
            wrench_contact=cw.wrench_contact,
            tilt_estimate=self._tilt(torque_xy[2], torque_xy[3], press),
            tool_twist=np.zeros(6),
            lambda_=0.0,
            sigma_min=float("nan"),
            manipulability=float("nan"),
            base_normal_scale=1.0,
            induced_normal_speed=0.0,
            arm_speed_scale=1.0,
            alignment_gain=0.0,
            trajectory_progress=0.0,
            flags=frozenset(flags),
        )
        result = StepResult(Command.zero(), Mode.STOPPED, modes.fault.value, tuple(events), diag)
        return new_state, result


def _manipulability(problem, J_tool: np.ndarray) -> float:  # noqa: ANN001
    """|det J_arm|: from the solve's eigenvalues when the base is blocked (free = arm), since
    det(J_a W_a⁻¹ J_aᵀ) = det(J_a)² / Π w_a; otherwise directly."""
    if isinstance(problem.free, slice) and problem.J.shape[0] == 6:
        det_sq = math.prod(problem.eigvals.tolist()) * math.prod(problem.w[3:].tolist())
        return math.sqrt(max(det_sq, 0.0))
    return abs(float(np.linalg.det(J_tool[:, 3:])))


__all__ = ["Diagnostics", "StepResult", "SurfaceTracker", "TrackerState"]

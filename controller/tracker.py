"""The surface tracker: the paper's whole control law, one pure ``step`` per control period.

Per tick: the contact sensing gives the pressing force and the filtered contact torques; the
mode machine advances; the hybrid task fills the tool-frame twist (x, y from the operator or a
trajectory, z from the admittance, φ_x, φ_y from the torque alignment, φ_z held); the operator's
base command is shaped; the weighted damped least-squares solve turns both into joint rates,
with the base command in the null space.

Motion is hold-to-run: while the operator's input is halted (stale, or the deadman released) the
tool's tangential command and the base stop at the deadman's deceleration, an approach or a
trajectory pauses, and the base only moves as the stopping command says (``controller.deadman``);
once the operator is lost the mode machine gives an approach up or leaves the contact
(``controller.modes``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from controller.base_shaping import ShapedBase, shape_base_command
from controller.bias_observer import BiasObserverState
from controller.configuration import Configuration, RobotModel
from controller.contact_sensing import ContactSensing, TorqueFilter
from controller.dexterity import Dexterity, assist_base_command, dexterity, keep_tool_reach
from controller.edge_hold import NO_HOLD
from controller.flags import Flag
from controller.joint_rates import JointRates, JointRateSolver
from controller.modes import IN_CONTACT, NEAR_SURFACE, Fault, Mode, ModeState, Request, advance
from controller.operator_input import accept_operator
from controller.params import ControllerParams
from controller.robot_io import Command, Feedback, OperatorInput
from controller.tool_twist import ToolTwist
from controller.tracker_state import Diagnostics, StepResult, TrackerState
from controller.trajectory import Trajectory
from controller.wrench import ContactWrench

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


class SurfaceTracker:
    """The control law with its parameters; ``step`` is pure in the state it is given."""

    def __init__(self, params: ControllerParams | None = None, robot: RobotModel | None = None):
        self.params = params or ControllerParams()
        self.robot = robot or RobotModel()
        self._sensing = ContactSensing(self.params, self.robot)
        self._twist = ToolTwist(self.params, self.robot, self._sensing.torque_lowpass)
        self._joint_rates = JointRateSolver(self.params, self.robot)
        # The contact point's measured twist feeds the curvature feed-forward, the kinematic
        # slope and the drift observer: computed in contact when one of them runs.
        al = self.params.alignment
        self._measure = al.feedforward or al.kinematic or self._sensing.observe_drift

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
        """One control period: feedback in, command and diagnostics out.

        The stages, in order: the contact sensing; the operator's input and the mode machine
        (stopped: a zero command, and done); the tool twist axis by axis (its tangential part
        kept within the arm's reach by the dexterity assistant's figures) and the drift
        observer; the base command's shaping; the odometry feedback and the joint-rate solve;
        the next state and the diagnostics.
        """
        cfg = feedback.kinematics
        if cfg is None:
            cfg = self.robot.configuration(feedback.q())
        events: list[str] = []
        flags: list[Flag] = []
        cw, press, torque_xy = self._sensing.sense(state, feedback, cfg)
        op, refused = accept_operator(state.operator, operator, state.operator_refused)
        stale = feedback.stamp - op.stamp > self.params.operator_timeout
        if stale:
            flags.append(Flag.STALE_INPUT)
        halted = stale or not op.enabled  # the deadman: stop, pause, hold the base
        modes, traj_time, traj_rate = self._advance_modes(
            state, requests, press, feedback, op, events
        )
        if modes.fault is not Fault.NONE and modes.mode is not Mode.STOPPED:
            flags.append(Flag.FORCE_LIMIT)
        mode = modes.mode
        if mode is Mode.STOPPED:
            return self._stopped(state, modes, op, refused, cw, press, torque_xy, events, flags)

        # The hybrid force/position task, tool frame: [x, y, z, φx, φy, φz] (φz held).
        in_contact = mode in IN_CONTACT
        tt = self._twist
        z_dot, v_z = tt.normal_axis(state, mode, press, halted)
        tool_xy, traj_time, traj_rate, progress = tt.tangential(
            state, mode, halted, op, traj_time, traj_rate
        )
        v_x, v_y = float(tool_xy[0]), float(tool_xy[1])
        measured = tt.measured(feedback, cfg) if in_contact and self._measure else None
        w_x, w_y, gain, curvature, edge, normal_map, kinematic = tt.alignment(
            state, in_contact, press, torque_xy, v_x, v_y, measured, cfg, feedback.stamp
        )
        if edge.left > 0.0:
            flags.append(Flag.EDGE_HOLD)
        dex, dex_due = self._dexterity(state, cfg)
        if in_contact and self.params.dexterity.keep_tool_reach:
            p = self.params
            b = p.base
            v_x, v_y, cut = keep_tool_reach(
                (v_x, v_y, v_z, w_x, w_y), dex, b.reach_floor, b.reach_time, p.tool_max_speed
            )
            if cut:
                flags.append(Flag.TOOL_REACH_LIMITED)
                tool_xy = np.array((v_x, v_y))
        drift = self._sensing.drift(state, in_contact, cw, press, measured)
        twist = np.array((v_x, v_y, v_z, w_x, w_y, 0.0))

        # The base: the operator's command shaped (13)-(15), carried by the null space (10).
        shaped = self._base_command(state, mode, halted, op, dex, cfg, flags)
        rd, p_ref = tt.with_odometry(
            state, feedback, cfg, in_contact, twist, tool_xy, shaped.velocity
        )
        rates = self._joint_rates.solve(
            feedback, cfg, state.qd_arm, rd, shaped.velocity, flags, base_blocked=halted
        )
        qd, qd_arm = rates[0], rates[1]
        if modes.loss_since is not None:
            flags.append(Flag.CONTACT_LOST)

        # Both named tuples are built positionally, in their fields' order: keyword matching on
        # 19 fields would cost more than building them.
        new_state = TrackerState(
            modes,
            z_dot,
            press,  # press_filtered
            v_z,  # axial_speed
            torque_xy,
            tool_xy,
            shaped.velocity,  # base_cmd
            qd_arm,
            state.bias,
            op,  # operator
            refused,  # operator_refused
            state.trajectory,
            traj_time,
            traj_rate,
            p_ref,
            dex,  # dexterity
            dex_due,  # dexterity_due
            curvature,
            drift,
            edge,
            normal_map,
            kinematic,
        )
        diag = self._diagnostics(
            cw, press, torque_xy, twist, rates, shaped, gain, progress, flags, dex, drift
        )
        command = Command(qd_arm=qd_arm, base_velocity=qd[:3])
        return new_state, StepResult(command, mode, modes.fault.value, tuple(events), diag)

    # --- the stages of the tick, in their order -----------------------------------------------

    def _advance_modes(
        self,
        state: TrackerState,
        requests: tuple[Request, ...],
        press: float,
        feedback: Feedback,
        op: OperatorInput,
        events: list[str],
    ) -> tuple[ModeState, float, float]:
        """The mode machine's tick (with the operator's last sample, for its loss), then the
        automatic mode's entry: refused (back to teleop) with no trajectory set, else the
        trajectory starts over. Returns (modes, trajectory time, trajectory rate)."""
        p = self.params
        traj = state.trajectory
        traj_done = traj is not None and state.traj_time >= traj.duration
        axial_step = abs(state.axial_speed) * p.dt
        modes, mode_events = advance(
            state.modes,
            requests,
            press,
            feedback.stamp,
            axial_step,
            traj_done,
            p.contact,
            op.stamp,
            p.operator_lost_after,
        )
        events.extend(mode_events)
        traj_time, traj_rate = state.traj_time, state.traj_rate
        if modes.mode is Mode.AUTO and state.modes.mode is not Mode.AUTO:
            if traj is None:
                events.append("automatic mode refused: no trajectory set; teleop")
                modes = replace(modes, mode=Mode.TELEOP, contact_mode=Mode.TELEOP)
            else:
                traj_time, traj_rate = 0.0, 1.0
                events.append(f"trajectory started ({traj.length:.2f} m, {traj.duration:.1f} s)")
        return modes, traj_time, traj_rate

    def _dexterity(self, state: TrackerState, cfg: Configuration) -> tuple[Dexterity, int]:
        """The dexterity assistant, every ``dexterity.every`` ticks (held in between). Returns
        (dexterity, ticks until the next update)."""
        due = state.dexterity_due - 1
        if due > 0:
            return state.dexterity, due
        p, limits = self.params, self.robot.limits
        dex = dexterity(
            self.robot.arm_reach,
            cfg.q,
            cfg.T_odom_contact[:3, 3],
            limits.lower,
            limits.upper,
            p.dexterity,
            cfg.J_tool,
        )
        return dex, p.dexterity.every

    def _base_command(
        self,
        state: TrackerState,
        mode: Mode,
        halted: bool,
        op: OperatorInput,
        dex: Dexterity,
        cfg: Configuration,
        flags: list[Flag],
    ) -> ShapedBase:
        """The operator's base command, in contact with the dexterity assistant's help, shaped
        (13)-(15) against the tool's normal; while ``halted`` none, reached at the deadman's
        stop deceleration."""
        p = self.params
        if halted:
            target, stop = _ZERO3, p.stop.base
        else:
            target, stop = op.base_velocity, None
            if mode in IN_CONTACT:
                assisted = assist_base_command(target, dex, p.dexterity)
                if assisted is not target:
                    flags.append(Flag.DEXTERITY_ASSIST)
                    target = assisted
        reach = (dex.reach_margin, dex.stretch_row) if mode in IN_CONTACT else None
        shaped = shape_base_command(
            target,
            state.base_cmd,
            cfg.J_tool[2, :3],
            p.base,
            p.dt,
            mode in NEAR_SURFACE,
            stop,
            reach,
        )
        if shaped.saturated:
            flags.append(Flag.BASE_SATURATED)
        if shaped.normal_scale < 1.0 or shaped.reach_scale < 1.0:
            flags.append(Flag.BASE_SCALED)
        if shaped.acceleration_limited:
            flags.append(Flag.BASE_ACCEL_LIMITED)
        return shaped

    # --- the outputs --------------------------------------------------------------------------

    def _diagnostics(
        self,
        cw: ContactWrench,
        press: float,
        torque_xy: TorqueFilter,
        twist: np.ndarray,
        rates: JointRates,
        shaped: ShapedBase,
        gain: float,
        progress: float,
        flags: list[Flag],
        dex: Dexterity,
        drift: BiasObserverState,
    ) -> Diagnostics:
        """The tick's diagnostics (positionally, in ``Diagnostics``' field order)."""
        _, _, scale, problem, manip = rates
        return Diagnostics(
            press,  # press_force
            self.params.force_setpoint - press,  # force_error
            cw.wrench_contact,
            self._sensing.tilt(torque_xy, press),  # tilt_estimate
            twist,  # tool_twist
            math.sqrt(problem.lambda_sq),  # lambda_
            problem.sigma_min,
            manip,  # manipulability
            shaped.normal_scale,  # base_normal_scale
            shaped.induced_normal_speed,
            scale,  # arm_speed_scale
            gain,  # alignment_gain
            progress,  # trajectory_progress
            frozenset(flags),
            dex.reach_margin,
            dex.joint_limit_margin,
            dex.direction,  # dexterity_direction
            dex.magnitude,  # dexterity_magnitude
            (drift.b_x, drift.b_y),  # force_drift
        )

    def _stopped(
        self,
        state: TrackerState,
        modes: ModeState,
        op: OperatorInput,
        refused: int,
        cw: ContactWrench,
        press: float,
        torque_xy: TorqueFilter,
        events: list[str],
        flags: list[Flag],
    ) -> tuple[TrackerState, StepResult]:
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
            edge=NO_HOLD,
        )
        diag = Diagnostics(
            press_force=press,
            force_error=self.params.force_setpoint - press,
            wrench_contact=cw.wrench_contact,
            tilt_estimate=self._sensing.tilt(torque_xy, press),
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


__all__ = ["Diagnostics", "StepResult", "SurfaceTracker", "TrackerState"]

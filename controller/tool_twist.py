"""The hybrid task's tool-frame twist [x, y, z, φx, φy, φz], axis by axis, each tick.

z is force-controlled (the admittance, ``controller.admittance``); x, y position-controlled (the
operator's or a trajectory's velocity, ramped, with the odometry feedback of eq. 7,
``controller.hybrid_task``); φx, φy follow the contact torques (eq. 8, ``controller.alignment``)
plus the curvature feed-forward (``controller.curvature``); φz is held.

While the operator's input is halted (stale or the deadman released, ``controller.deadman``)
the approach pauses and x, y come to zero at the deadman's deceleration.
"""

from __future__ import annotations

import math

import numpy as np

from controller.admittance import admittance_step
from controller.alignment import (
    AlignmentParams,
    alignment_rates_xy,
    lowpass_coefficient,
    scheduled_gain,
    with_feedforward,
)
from controller.configuration import Configuration, RobotModel
from controller.contact_sensing import TorqueFilter
from controller.curvature import (
    CurvatureState,
    Matrix2,
    centre_bound,
    centre_velocity,
    coupling,
    curvature_update,
    feedforward_rates,
    times,
    tip_speed,
    tool_curvature,
)
from controller.edge_hold import NO_HOLD, EdgeHold, edge_hold_update
from controller.hybrid_task import odometry_correction, ramp_vector
from controller.kinematic_tilt import (
    NO_KINEMATIC_TILT,
    KinematicTilt,
    fused_torques,
    kinematic_update,
    settle_samples,
)
from controller.modes import IN_CONTACT, Mode
from controller.normal_map import NormalMap
from controller.params import ControllerParams
from controller.robot_io import Feedback, OperatorInput
from controller.scalar import clamp
from controller.tracker_state import TrackerState

_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False
_NO_CURVATURE = CurvatureState()


def edge_curvature(curvature: CurvatureState, m: Matrix2, params: AlignmentParams) -> float:
    """The curvature [rad/m] an edge is told from: the tightest the feed-forward has learned
    (largest entry of A = M B, M the dome's ``coupling``), at least ``edge_curvature``, at most
    ``curvature_max``."""
    learned = tool_curvature(curvature, m)
    return min(params.curvature_max, max(params.edge_curvature, learned))


class ToolTwist:
    """The twist's rules for one parameter set (the curvature's forgetting factor, the torque
    filter's coefficient its feed-forward filters with)."""

    def __init__(self, params: ControllerParams, robot: RobotModel, torque_lowpass: float) -> None:
        self.params = params
        self.robot = robot
        self._torque_lowpass = torque_lowpass
        self._forget = 1.0 - params.dt / params.alignment.curvature_memory_s
        self._kinematic_lowpass = lowpass_coefficient(
            params.alignment.kinematic_cutoff_hz, params.dt
        )
        self._kinematic_settle = settle_samples(params.alignment.kinematic_cutoff_hz, params.dt)

    def normal_axis(
        self, state: TrackerState, mode: Mode, press: float, halted: bool
    ) -> tuple[float, float]:
        """Tool z: the approach speed (none while the operator's input is ``halted``: the
        approach is hold-to-run), the retract speed, in contact the admittance (9) on the
        pressing force. Returns (admittance velocity, commanded z speed) [m/s].

        The approach pauses at once, as it starts: its speed (at most 0.2 m/s) is a step either
        way, and ``contact.approach_speed`` is set at start only."""
        p = self.params
        if mode is Mode.APPROACH:
            return 0.0, 0.0 if halted else p.contact.approach_speed
        if mode is Mode.RETRACT:
            return 0.0, -p.contact.retract_speed
        if mode not in IN_CONTACT:
            return 0.0, 0.0
        z_dot = state.z_dot
        if state.modes.mode not in IN_CONTACT:
            z_dot = state.axial_speed  # continue the approach speed: no jump at contact
        z_dot = admittance_step(z_dot, press, p.force_setpoint, p.admittance, p.dt)
        if press < p.contact.loss_force:
            # Nothing felt: come back in no faster than an approach, never at admittance speed.
            z_dot = min(z_dot, p.contact.approach_speed)
        return z_dot, z_dot

    def tangential(
        self,
        state: TrackerState,
        mode: Mode,
        halted: bool,
        op: OperatorInput,
        traj_time: float,
        traj_rate: float,
    ) -> tuple[np.ndarray, float, float, float]:
        """Tool x, y in contact: the trajectory's velocity in automatic mode, else the
        operator's, ramped to within the tool's acceleration and speed; out of contact, none.

        While the operator's input is ``halted`` the command decelerates to zero at
        ``stop.deceleration`` whatever the mode (the deadman's stop, bounded in time), and a
        trajectory pauses with it: its time runs at the rate the stopping tool still covers
        its path, so that it resumes where the tool stopped. Returns (velocity (2,) [m/s],
        trajectory time, trajectory rate, trajectory progress)."""
        p, dt = self.params, self.params.dt
        traj = state.trajectory
        auto = mode is Mode.AUTO and traj is not None
        if halted:
            tool_xy = ramp_vector(state.tool_xy, _ZERO2, p.stop.deceleration * dt, p.tool_max_speed)
            if not auto:
                return tool_xy, traj_time, traj_rate, 0.0
            assert traj is not None
            sample = traj.sample(min(traj_time, traj.duration))
            speed = math.hypot(*sample.velocity.tolist())
            (x, y) = tool_xy.tolist()
            if x == 0.0 and y == 0.0:
                traj_rate = 0.0
            elif speed > 0.0:
                traj_rate = min(traj_rate, math.hypot(x, y) / speed)
            traj_time += traj_rate * dt
            return tool_xy, traj_time, traj_rate, sample.progress
        xy_target, progress = _ZERO2, 0.0
        if mode in IN_CONTACT:
            if auto:
                assert traj is not None
                traj_rate += clamp(1.0 - traj_rate, -dt / 0.3, dt / 0.3)
                sample = traj.sample(min(traj_time, traj.duration))
                xy_target = sample.velocity * traj_rate
                progress = sample.progress
                traj_time += traj_rate * dt
            else:
                xy_target = op.tool_velocity
        tool_xy = ramp_vector(state.tool_xy, xy_target, p.tool_acceleration * dt, p.tool_max_speed)
        return tool_xy, traj_time, traj_rate, progress

    def measured(self, feedback: Feedback, cfg: Configuration) -> list[float]:
        """The contact point's measured twist, tool frame (the surface is still), 6 floats."""
        qd_measured = np.concatenate((feedback.base_velocity, feedback.qd_arm))
        return (cfg.J_tool @ qd_measured).tolist()

    def alignment(
        self,
        state: TrackerState,
        in_contact: bool,
        press: float,
        torque_xy: TorqueFilter,
        v_x: float,
        v_y: float,
        measured: list[float] | None,
        cfg: Configuration,
        stamp: float,
    ) -> tuple[float, float, float, CurvatureState, EdgeHold, NormalMap | None, KinematicTilt]:
        """Tool φx, φy in contact: the torque alignment (8), its gain scheduled by the
        tangential speed, along the path on the slope the tool's motion reads
        (``controller.kinematic_tilt``), plus the curvature feed-forward, learned from what the
        tool did, not what it was told (speed limits, damping, the odometry correction and the
        base's slip all sit in between), and where the normal map knows the surface ahead, its
        feed-forward instead (``controller.normal_map``), all held over an edge
        (``controller.edge_hold``). Out of contact none, and the curvature is forgotten (a new
        contact may be on another surface); the map is kept.
        Returns (φ̇x, φ̇y [rad/s], gain, curvature, edge hold, normal map, kinematic tilt)."""
        normal_map = state.normal_map
        if not in_contact:
            if normal_map is not None:
                normal_map.reset_filter()
            return 0.0, 0.0, 0.0, _NO_CURVATURE, NO_HOLD, normal_map, NO_KINEMATIC_TILT
        p, al = self.params, self.params.alignment
        tau_x, tau_y = torque_xy[2], torque_xy[3]
        gain = scheduled_gain(math.hypot(v_x, v_y), al)
        radius = self.robot.tool.pad_radius
        pressing = press > p.contact.contact_force
        lever = radius * press if pressing else 0.0
        # The dome centre's velocity, for the kinematic slope and the curvature's regression.
        u_x = u_y = 0.0
        if measured is not None:
            u_x, u_y = centre_velocity(measured[0], measured[1], measured[3], measured[4], radius)
        kinematic, k_x, k_y = NO_KINEMATIC_TILT, tau_x, tau_y
        # Sampled while pressing and not held over an edge; started afresh after either.
        if al.kinematic and measured is not None and pressing and state.edge.left <= 0.0:
            kinematic = kinematic_update(
                state.kinematic, u_x, u_y, measured[2], self._kinematic_lowpass
            )
            k_x, k_y = fused_torques(
                kinematic,
                tau_x,
                tau_y,
                lever,
                v_x,
                v_y,
                self._kinematic_settle,
                al.kinematic_min_speed,
                al.kinematic_min_cos,
                al.kinematic_max_slope,
                al.kinematic_gain,
            )
        w_x, w_y = alignment_rates_xy(k_x, k_y, gain, al)
        curvature, edge = state.curvature, state.edge
        if al.feedforward:
            m = coupling(curvature, radius)
            w_x, w_y = times(m, w_x, w_y)  # the torque term's turn, through the dome's coupling
            f_x, f_y = times(m, *feedforward_rates(curvature, v_x, v_y))
            tau_rate_x = (tau_x - state.torque_xy[2]) / p.dt
            tau_rate_y = (tau_y - state.torque_xy[3]) / p.dt
            assert measured is not None
            updated = curvature_update(
                curvature,
                u_x,
                u_y,
                measured[3],
                measured[4],
                tau_rate_x,
                tau_rate_y,
                lever,
                self._torque_lowpass,
                self._forget,
                al.feedforward_min_speed,
                centre_bound(al.curvature_max, radius),
                radius,
            )
            edge = self._edge(edge, updated, m, state.torque_xy, tau_x, tau_y, lever)
            held = edge.left > 0.0
            if al.normal_map:
                if normal_map is None:
                    normal_map = NormalMap(
                        al.map_cell,
                        al.map_radius,
                        al.map_min_age_s,
                        al.map_memory_s,
                        self.robot.tool.pad_radius,
                    )
                f_x, f_y = self._map_feedforward(
                    normal_map, cfg, updated, tau_x, tau_y, lever, held, v_x, v_y, curvature, stamp
                )
            if held:  # over an edge: hold, and learn no curvature from it
                w_x = w_y = f_x = f_y = 0.0
                updated = _keep_estimate(updated, curvature)
            w_x, w_y = with_feedforward(w_x, w_y, f_x, f_y, al)
            curvature = updated
        return w_x, w_y, gain, curvature, edge, normal_map, kinematic

    def _map_feedforward(
        self,
        normal_map: NormalMap,
        cfg: Configuration,
        updated: CurvatureState,
        tau_x: float,
        tau_y: float,
        lever: float,
        held: bool,
        v_x: float,
        v_y: float,
        curvature: CurvatureState,
        stamp: float,
    ) -> tuple[float, float]:
        """Writes this tick into the map; the feed-forward: the map's for the part of the
        velocity its cells see, the curvature's (``curvature``) for the rest."""
        al = self.params.alignment
        sliding = tip_speed(updated, self.robot.tool.pad_radius) >= al.feedforward_min_speed
        pressing = lever > 0.0
        m_x, m_y = (tau_x / lever, tau_y / lever) if pressing else (0.0, 0.0)
        T = cfg.T_odom_contact
        store = pressing and sliding and not held
        normal_map.write(T, m_x, m_y, self._torque_lowpass, stamp, store)
        g_x, g_y, u_x, u_y = normal_map.feedforward_held(
            T, m_x, m_y, v_x, v_y, al.map_lead_s, stamp
        )
        # The map's rate for the part of the velocity it sees, the curvature's for the rest.
        r_x, r_y = times(
            coupling(curvature, self.robot.tool.pad_radius),
            *feedforward_rates(curvature, v_x - u_x, v_y - u_y),
        )
        return g_x + r_x, g_y + r_y

    def _edge(
        self,
        edge: EdgeHold,
        updated: CurvatureState,
        m: Matrix2,
        before: TorqueFilter,
        tau_x: float,
        tau_y: float,
        lever: float,
    ) -> EdgeHold:
        """The edge hold after this tick (none while not pressing or switched off)."""
        p, al = self.params, self.params.alignment
        if al.edge_factor <= 0.0 or lever <= 0.0:
            return NO_HOLD
        speed = tip_speed(updated, self.robot.tool.pad_radius)
        misalignment = math.hypot(tau_x, tau_y) / lever
        growth = (misalignment - math.hypot(before[2], before[3]) / lever) / p.dt
        return edge_hold_update(
            edge,
            misalignment,
            growth,
            speed,
            speed >= al.feedforward_min_speed,
            al.edge_factor * edge_curvature(updated, m, al),
            al.edge_hold_distance,
            p.dt,
        )

    def with_odometry(
        self,
        state: TrackerState,
        feedback: Feedback,
        cfg: Configuration,
        in_contact: bool,
        twist: np.ndarray,
        tool_xy: np.ndarray,
        base_cmd: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The twist the solve tracks (6,): the commanded ``twist``, in contact with the
        odometry feedback (7) on x, y against a reference the contact carries, given the shaped
        base command ``base_cmd`` (3,). Returns (twist, the reference of the contact point in
        odom or None)."""
        if not in_contact:
            return twist, None
        J_tool = cfg.J_tool
        (c_x, c_y), p_ref = odometry_correction(
            state.p_ref if state.modes.mode in IN_CONTACT else None,
            cfg.T_odom_contact[:3, 3],
            cfg.R_odom_contact,
            tool_xy,
            J_tool[:2, :3],
            feedback.base_velocity - base_cmd,
            self.params,
        )
        v_x, v_y, v_z, w_x, w_y, _ = twist.tolist()
        return np.array((v_x + c_x, v_y + c_y, v_z, w_x, w_y, 0.0)), p_ref


def _keep_estimate(updated: CurvatureState, before: CurvatureState) -> CurvatureState:
    """``updated`` (its filters moved on) with the estimate and covariance of ``before``."""
    return updated._replace(
        a11=before.a11,
        a12=before.a12,
        a21=before.a21,
        a22=before.a22,
        p11=before.p11,
        p12=before.p12,
        p22=before.p22,
    )


__all__ = ["ToolTwist"]

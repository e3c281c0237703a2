"""Tool perpendicularity: drive the contact-point torques to zero (paper eq. 8).

    φ̇_x = K τ_x,   φ̇_y = K τ_y

A dome pad pressed off-normal by θ feels a torque about its tip of about R·F·sin θ (R: dome
radius), and turning the tool with the sign of that torque brings it back to the normal, so K > 0.
K is scheduled by the tangential speed (the paper's adaptive law): low when the tool creeps, where
a high gain makes it wiggle, and high when it moves fast over curvature; bounded on both sides.
The torque is low-pass filtered first (two first-order stages): on raw torque the loop rings at
the tool's own inertia and at a mode of the arm near 20 Hz.

The rate is bounded by speed and curvature: the torque term by ``feedback_rate``, the curvature
feed-forward φ̇* = A v (``controller.curvature``) added on top, and the sum by ``max_rate``
(the safety bound, set at start only). Over a pipe of radius r slid across at v the normal turns
at v / r (0.8 rad/s at 4 cm/s on r = 5 cm): a single fixed bound either lets the torque term
turn the tool that fast on noise, or leaves the tool behind the curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.errors import ParameterError
from controller.scalar import clamp
from controller.trajectory import require_real


@dataclass(frozen=True, slots=True)
class AlignmentParams:
    """Attributes:
    gain_ref: K at speed_ref [rad/s per N·m].
    speed_ref: tangential speed at which K = gain_ref [m/s].
    gain_min, gain_max: bounds of the scheduled K [rad/s per N·m].
    torque_cutoff_hz: cut-off of each of the two first-order low-pass stages on τ_x, τ_y [Hz].
    feedback_rate: bound on the torque term K τ of each of φ̇_x, φ̇_y [rad/s].
    max_rate: bound on |φ̇_x|, |φ̇_y|, torque term and curvature feed-forward together [rad/s].
    feedforward: add the curvature feed-forward φ̇* = A v of ``controller.curvature``.
    curvature_memory_s: forgetting time of its least-squares estimate [s].
    curvature_max: bound on each entry of A, about 1/(smallest radius of curvature) [rad/m].
    feedforward_min_speed: tangential speed below which A is not updated [m/s].
    edge_factor: a misalignment growing faster than edge_factor × κ × the speed is an edge,
        over which the tool's orientation is held (``controller.edge_hold``; with the
        feed-forward only); 0 turns it off [-]. κ: the tightest curvature the feed-forward has
        learned (the largest entry of A), at least edge_curvature, at most curvature_max.
    edge_curvature: the least κ [rad/m]: on a surface the tool has felt flat, a misalignment
        growing faster than a curve of this radius would make it grow is an edge.
    edge_hold_distance: the most the tool slides while such a hold lasts [m].
    normal_map: learn a map of the normal the tool felt and turn the tool ahead of it on the
        passes that follow (``controller.normal_map``; with the feed-forward only).
    map_cell: the map's cell [m].
    map_radius: how far across the path the map's cells are read [m] (the kernel's sigma is
        half of it; a raster's step-over should be under it).
    map_min_age_s: cells younger than this are not read (the tool's own wake) [s].
    map_memory_s: cells older than this are not read [s].
    map_lead_s: the map's feed-forward is read this far ahead of the tool [s].
    kinematic: along the path, act on the slope the tool's motion reads instead of the
        torques (``controller.kinematic_tilt``).
    kinematic_cutoff_hz: cut-off of each of the two low-pass stages on the dome centre's
        velocity [Hz].
    kinematic_gain: the alignment's gain on the slope, times K [-].
    kinematic_min_speed: the filtered speed from which the slope is used, at full weight from
        twice it [m/s].
    kinematic_min_cos: the cosine between the filtered direction and the commanded one at
        which the slope's weight has fallen linearly to 0 (from 1 where they agree) [-].
    kinematic_max_slope: a slope above this is a step or a force transient, not read [rad].
    """

    gain_ref: float = 1.5
    speed_ref: float = 0.05
    gain_min: float = 1.2
    gain_max: float = 4.0
    torque_cutoff_hz: float = 1.5
    feedback_rate: float = 0.5
    max_rate: float = 1.5
    feedforward: bool = True
    curvature_memory_s: float = 8.0
    curvature_max: float = 20.0
    feedforward_min_speed: float = 0.01
    edge_factor: float = 1.5
    edge_curvature: float = 15.0
    edge_hold_distance: float = 0.05
    normal_map: bool = False
    map_cell: float = 0.01
    map_radius: float = 0.04
    map_min_age_s: float = 1.0
    map_memory_s: float = 300.0
    map_lead_s: float = 0.05
    kinematic: bool = True
    kinematic_cutoff_hz: float = 2.0
    kinematic_gain: float = 1.75
    kinematic_min_speed: float = 0.02
    kinematic_min_cos: float = 0.7
    kinematic_max_slope: float = 0.1

    def __post_init__(self) -> None:
        if not 0.0 <= self.gain_ref <= 100.0:
            raise ParameterError(f"alignment.gain_ref = {self.gain_ref} must be in [0, 100]")
        if not 0.001 <= self.speed_ref <= 1.0:
            raise ParameterError(
                f"alignment.speed_ref = {self.speed_ref} m/s must be in [0.001, 1]"
            )
        if not 0.0 <= self.gain_min <= self.gain_max <= 100.0:
            raise ParameterError(
                f"alignment.gain_min = {self.gain_min}, gain_max = {self.gain_max}: "
                "need 0 <= gain_min <= gain_max <= 100"
            )
        if not 0.1 <= self.torque_cutoff_hz <= 100.0:
            raise ParameterError(
                f"alignment.torque_cutoff_hz = {self.torque_cutoff_hz} must be in [0.1, 100]"
            )
        if not 0.0 < self.max_rate <= 3.0:
            raise ParameterError(f"alignment.max_rate = {self.max_rate} rad/s must be in (0, 3]")
        if not 0.0 < self.feedback_rate <= self.max_rate:
            raise ParameterError(
                f"alignment.feedback_rate = {self.feedback_rate} rad/s must be in "
                f"(0, max_rate = {self.max_rate}]"
            )
        if not isinstance(self.feedforward, bool):
            raise ParameterError(
                f"alignment.feedforward = {self.feedforward!r} must be true or false"
            )
        if not 0.5 <= self.curvature_memory_s <= 600.0:
            raise ParameterError(
                f"alignment.curvature_memory_s = {self.curvature_memory_s} s must be in [0.5, 600]"
            )
        if not 0.0 <= self.curvature_max <= 1000.0:
            raise ParameterError(
                f"alignment.curvature_max = {self.curvature_max} rad/m must be in [0, 1000]"
            )
        if not 0.0 < self.feedforward_min_speed <= 1.0:
            raise ParameterError(
                f"alignment.feedforward_min_speed = {self.feedforward_min_speed} m/s "
                "must be in (0, 1]"
            )
        if not (math.isfinite(self.edge_factor) and 0.0 <= self.edge_factor <= 100.0):
            raise ParameterError(
                f"alignment.edge_factor = {self.edge_factor} must be in [0, 100] (0: off)"
            )
        if not (
            math.isfinite(self.edge_curvature) and 0.0 <= self.edge_curvature <= self.curvature_max
        ):
            raise ParameterError(
                f"alignment.edge_curvature = {self.edge_curvature} rad/m must be in "
                f"[0, curvature_max = {self.curvature_max}]"
            )
        if not (math.isfinite(self.edge_hold_distance) and 0.001 <= self.edge_hold_distance <= 1.0):
            raise ParameterError(
                f"alignment.edge_hold_distance = {self.edge_hold_distance} m must be in [0.001, 1]"
            )
        if not isinstance(self.normal_map, bool):
            raise ParameterError(
                f"alignment.normal_map = {self.normal_map!r} must be true or false"
            )
        if not (math.isfinite(self.map_cell) and 0.001 <= self.map_cell <= 0.1):
            raise ParameterError(f"alignment.map_cell = {self.map_cell} m must be in [0.001, 0.1]")
        if not (math.isfinite(self.map_radius) and self.map_cell <= self.map_radius <= 0.5):
            raise ParameterError(
                f"alignment.map_radius = {self.map_radius} m must be in "
                f"[map_cell = {self.map_cell}, 0.5]"
            )
        if not (math.isfinite(self.map_min_age_s) and 0.0 <= self.map_min_age_s <= 60.0):
            raise ParameterError(
                f"alignment.map_min_age_s = {self.map_min_age_s} s must be in [0, 60]"
            )
        if not (
            math.isfinite(self.map_memory_s) and self.map_min_age_s < self.map_memory_s <= 86400.0
        ):
            raise ParameterError(
                f"alignment.map_memory_s = {self.map_memory_s} s must be in "
                f"(map_min_age_s = {self.map_min_age_s}, 86400]"
            )
        if not (math.isfinite(self.map_lead_s) and 0.0 <= self.map_lead_s <= 2.0):
            raise ParameterError(f"alignment.map_lead_s = {self.map_lead_s} s must be in [0, 2]")
        self._check_kinematic()

    def _check_kinematic(self) -> None:
        if not isinstance(self.kinematic, bool):
            raise ParameterError(f"alignment.kinematic = {self.kinematic!r} must be true or false")
        for name, unit, low, high in (
            ("kinematic_cutoff_hz", "Hz", 0.1, 100.0),
            ("kinematic_gain", "", 0.0, 10.0),
            ("kinematic_min_speed", "m/s", 0.001, 1.0),
            ("kinematic_max_slope", "rad", 0.0, 1.0),
        ):
            require_real("alignment", name, getattr(self, name), unit, low, high, low_open=False)
        if not (math.isfinite(self.kinematic_min_cos) and -1.0 <= self.kinematic_min_cos < 1.0):
            raise ParameterError(
                f"alignment.kinematic_min_cos = {self.kinematic_min_cos} must be in [-1, 1)"
            )


def scheduled_gain(tangential_speed: float, params: AlignmentParams) -> float:
    """K proportional to the tangential speed [m/s], clamped to [gain_min, gain_max]."""
    k = params.gain_ref * tangential_speed / params.speed_ref
    return clamp(k, params.gain_min, params.gain_max)


def lowpass_coefficient(cutoff_hz: float, dt: float) -> float:
    """Coefficient a of the filter y += a (x − y) for a cut-off [Hz] at period dt [s]."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + tau)


def alignment_rates(torque_xy: np.ndarray, gain: float, params: AlignmentParams) -> np.ndarray:
    """(φ̇_x, φ̇_y) [rad/s] from the filtered contact-point torques τ_x, τ_y [N·m], shape (2,)."""
    return np.array(alignment_rates_xy(float(torque_xy[0]), float(torque_xy[1]), gain, params))


def alignment_rates_xy(
    tau_x: float, tau_y: float, gain: float, params: AlignmentParams
) -> tuple[float, float]:
    """Eq. (8) on plain floats, bounded by feedback_rate."""
    limit = params.feedback_rate
    return clamp(gain * tau_x, -limit, limit), clamp(gain * tau_y, -limit, limit)


def with_feedforward(
    w_x: float, w_y: float, f_x: float, f_y: float, params: AlignmentParams
) -> tuple[float, float]:
    """The torque term's rates (bounded by feedback_rate) plus the feed-forward's [rad/s],
    bounded by max_rate: the bound feedback_rate + |A v| the module's docstring describes."""
    limit = params.max_rate
    return clamp(w_x + f_x, -limit, limit), clamp(w_y + f_y, -limit, limit)

"""The position-controlled rows (tool x, y) of the hybrid task: rate limiting and eq. (7).

The force-controlled row (z) lives in ``admittance``, the orientation rows in ``alignment``.
"""

from __future__ import annotations

import math

import numpy as np

from controller.params import ControllerParams
from controller.scalar import clamp

_MAX_CORRECTION = 0.05  # [m/s] bound on the eq. (7) correction
_MAX_ERROR = 0.05  # [m] a larger tangential error resets the reference (e.g. after slip)


def ramp_vector(current: np.ndarray, target: np.ndarray, max_step: float, max_norm: float):
    """Moves ``current`` toward ``target`` by at most ``max_step`` (Euclidean), norm ≤ max_norm.

    Args:
        current, target: tangential velocities [m/s], (2,).
        max_step: largest change this tick [m/s] (acceleration limit × dt).
        max_norm: speed bound [m/s].
    """
    (cx, cy), (tx, ty) = current.tolist(), target.tolist()
    dx, dy = tx - cx, ty - cy
    d = math.hypot(dx, dy)
    if d > max_step:
        dx, dy = dx * max_step / d, dy * max_step / d
    x, y = cx + dx, cy + dy
    n = math.hypot(x, y)
    if n > max_norm:
        x, y = x * max_norm / n, y * max_norm / n
    return np.array((x, y))


def odometry_correction(
    p_ref: np.ndarray | None,
    p_odom_contact: np.ndarray,
    R_odom_contact: np.ndarray,
    tool_xy: np.ndarray,
    J_xy_base: np.ndarray,
    base_velocity_error: np.ndarray,
    params: ControllerParams,
) -> tuple[tuple[float, float], np.ndarray]:
    """Eq. (7): closed-loop compensation of the tangential rows from odometry.

    Two parts: K_p e_p, where e_p is the tangential error of the contact point (measured through
    odometry and forward kinematics) against a reference that integrates the commanded tangential
    velocity; and, when enabled, the measured base velocity error fed forward through the base
    columns of J (what the base's lag adds to the tool's motion).

    Args:
        p_ref: reference contact-point position in odom [m] (3,), None to start from here.
        p_odom_contact: measured contact-point position in odom [m] (3,).
        R_odom_contact: contact frame orientation (3, 3).
        tool_xy: tangential velocity commanded this tick [m/s] (2,).
        J_xy_base: tool x, y rows of the base columns of J, (2, 3).
        base_velocity_error: measured − commanded base twist (3,).
        params: odometry_gain and odometry_velocity_feedback.

    Returns:
        (correction to add to rd[0:2] [m/s] (two floats), next reference (3,)).
    """
    # Three axes: plain floats (numpy's per-call cost would dominate).
    p = p_odom_contact.tolist()
    ref = p if p_ref is None else p_ref.tolist()
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_odom_contact.tolist()
    e0, e1, e2 = ref[0] - p[0], ref[1] - p[1], ref[2] - p[2]
    # Rᵀ e: the error in tool axes.
    ex = e0 * r00 + e1 * r10 + e2 * r20
    ey = e0 * r01 + e1 * r11 + e2 * r21
    ez = e0 * r02 + e1 * r12 + e2 * r22
    if math.hypot(ex, ey) > _MAX_ERROR:
        ref, ex, ey, ez = p, 0.0, 0.0, 0.0
    cx, cy = params.odometry_gain * ex, params.odometry_gain * ey
    if params.odometry_velocity_feedback:
        (j00, j01, j02), (j10, j11, j12) = J_xy_base.tolist()
        b0, b1, b2 = base_velocity_error.tolist()
        cx -= j00 * b0 + j01 * b1 + j02 * b2
        cy -= j10 * b0 + j11 * b1 + j12 * b2
    cx = clamp(cx, -_MAX_CORRECTION, _MAX_CORRECTION)
    cy = clamp(cy, -_MAX_CORRECTION, _MAX_CORRECTION)
    # The reference moves with the command along the surface and follows the measurement along
    # the normal, which the force loop owns: in tool axes, next = ref + R (v dt, −e_z).
    tx, ty = tool_xy.tolist()
    sx, sy, sz = tx * params.dt, ty * params.dt, -ez
    p_next = np.array(
        (
            ref[0] + (r00 * sx + r01 * sy + r02 * sz),
            ref[1] + (r10 * sx + r11 * sy + r12 * sz),
            ref[2] + (r20 * sx + r21 * sy + r22 * sz),
        )
    )
    return (cx, cy), p_next

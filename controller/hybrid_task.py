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
) -> tuple[np.ndarray, np.ndarray]:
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
        (correction to add to rd[0:2] [m/s] (2,), next reference (3,)).
    """
    if p_ref is None:
        p_ref = p_odom_contact
    error_tool = (p_ref - p_odom_contact) @ R_odom_contact  # Rᵀ e, (3,)
    if math.hypot(error_tool[0], error_tool[1]) > _MAX_ERROR:
        p_ref, error_tool = p_odom_contact, np.zeros(3)
    correction = params.odometry_gain * error_tool[:2]
    if params.odometry_velocity_feedback:
        correction = correction - J_xy_base @ base_velocity_error
    cx = clamp(float(correction[0]), -_MAX_CORRECTION, _MAX_CORRECTION)
    cy = clamp(float(correction[1]), -_MAX_CORRECTION, _MAX_CORRECTION)
    # The reference moves with the command along the surface and follows the measurement along
    # the normal, which the force loop owns: in tool axes, next = ref + (v dt, −e_z).
    step_tool = np.array(
        (float(tool_xy[0]) * params.dt, float(tool_xy[1]) * params.dt, -float(error_tool[2]))
    )
    p_next = p_ref + R_odom_contact @ step_tool
    return np.array((cx, cy)), p_next

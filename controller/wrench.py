"""The wrench chain: F/T sensor → bias (``controller.tare``) → tool gravity compensation →
contact point.

Sign convention (the one place it is stated; docs/conventions.md repeats it):
    A wrench is what the outside world applies to the tool. The sensor reports the wrench on the
    tool side of the flange, in tool0 axes, about the tool0 origin, and so includes the tool's own
    weight. Pressing the pad on a surface pushes the tool back along −z of the contact frame, so
    the pressing force is ``F_press = −f_z`` at the contact point: a positive magnitude, which
    the operator sets and reads ("press with 25 N").
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller.description import ToolInertial
from controller.scalar import clamp

GRAVITY_ODOM = np.array([0.0, 0.0, -9.81])  # [m/s^2], REP-103 z up
IDENTITY = np.eye(3)  # pass this very object for a coaxial tool: the rotation is skipped
IDENTITY.flags.writeable = False
_G_Z = float(GRAVITY_ODOM[2])
_Z_AXIS = [0.0, 0.0, 1.0]  # the contact z axis in tool0 for a coaxial tool (IDENTITY)


class ContactWrench(NamedTuple):
    """The external wrench at the contact point.

    Attributes:
        wrench_contact: [f (3) N, τ (3) N·m] in contact-frame axes about the contact point, (6,).
        press_force: −f_z [N], positive when pressing.
        contact_point: where the moment is taken, in tool0 [m]: the pad tip moved in by the
            pad's compression under ``press_force``.
    """

    wrench_contact: np.ndarray
    press_force: float
    contact_point: tuple[float, float, float] = (0.0, 0.0, 0.0)


def tool_gravity_wrench(R_odom_flange: np.ndarray, tool: ToolInertial) -> np.ndarray:
    """The tool's weight as the sensor sees it at this orientation, [f, τ] in tool0, (6,)."""
    return np.array(_gravity(R_odom_flange, tool))


def _gravity(R_odom_flange: np.ndarray, tool: ToolInertial) -> tuple[float, ...]:
    # Rᵀ g with g = (0, 0, −9.81): −9.81 times the third row of R; τ = c × f.
    mg = tool.mass * _G_Z
    r = R_odom_flange[2].tolist()
    fx, fy, fz = mg * r[0], mg * r[1], mg * r[2]
    cx, cy, cz = tool.com_xyz
    return (fx, fy, fz, cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx)


def contact_wrench(
    wrench_sensor: np.ndarray,
    bias: np.ndarray,
    R_odom_flange: np.ndarray,
    R_flange_contact: np.ndarray,
    tool: ToolInertial,
) -> ContactWrench:
    """Turns a raw sensor reading into the external wrench at the contact point.

    Args:
        wrench_sensor: raw reading [f, τ] in tool0 about its origin, (6,).
        bias: sensor bias captured by a tare (``controller.tare``) (6,), subtracted first.
        R_odom_flange: orientation of tool0 (3, 3), for the gravity of the tool.
        R_flange_contact: orientation of the contact frame in tool0 (3, 3).
        tool: the tool's mass, centre of mass, contact point and pad compliance (from the
            description).
    """
    g = _gravity(R_odom_flange, tool)
    w = (wrench_sensor - bias).tolist()
    fx, fy, fz = w[0] - g[0], w[1] - g[1], w[2] - g[2]
    px, py, pz = tool.contact_xyz
    if tool.pad_stiffness > 0.0:
        # A compliant pad touches the surface closer to the flange by its compression F/k:
        # the moment is taken about where the pad really touches, so friction has no lever.
        axis = _Z_AXIS if R_flange_contact is IDENTITY else R_flange_contact[:, 2].tolist()
        press = -(fx * axis[0] + fy * axis[1] + fz * axis[2])
        depth = clamp(press / tool.pad_stiffness, 0.0, tool.pad_travel)
        px, py, pz = px - depth * axis[0], py - depth * axis[1], pz - depth * axis[2]
    # The moment moved to the pad tip: τ_contact = τ − p × f.
    tx = w[3] - g[3] - (py * fz - pz * fy)
    ty = w[4] - g[4] - (pz * fx - px * fz)
    tz = w[5] - g[5] - (px * fy - py * fx)
    # Into contact-frame axes: Rᵀ f, Rᵀ τ (nothing to do for a tool coaxial with the flange).
    if R_flange_contact is IDENTITY:
        return ContactWrench(np.array((fx, fy, fz, tx, ty, tz)), -fz, (px, py, pz))
    out = np.array(((fx, fy, fz), (tx, ty, tz))) @ R_flange_contact
    return ContactWrench(out.reshape(6), -float(out[0, 2]), (px, py, pz))

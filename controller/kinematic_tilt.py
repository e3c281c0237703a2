"""The misalignment along the path, read from how the tool moves, fused with the torques'.

A dome pad sliding on a surface keeps its centre at the pad radius from it: the centre moves
tangentially, u · n = 0. In the tool frame (z along the tool, toward the surface) the outward
normal is n ≈ (ν_x, ν_y, −1), ν the misalignment the torques measure as (−τ_y, τ_x) / (R F),
so the centre's velocity toward the surface is

    u_z = ν · (u_x, u_y):

while the tool slides at speed s along û, its speed along its own axis is s times the part of
ν along û. That reading comes from the joint encoders and the odometry (``ToolTwist.measured``),
not from the F/T sensor. On the simulated UR5e the contact torque's noise is mostly the force
noise times the 0.16 m sensor-to-contact lever. Offline, on a dented-panel run's log, the
slope (two low-pass stages at 2 Hz) erred from the true normal along the path by 0.96° RMS,
the torque (at the 1.5 Hz the torque loop filters with) by 1.49° (docs/control.md).

So along the path the slope replaces the torques' reading (across it, where the slope says
nothing, the torques stay), and the alignment's gain acts on it ``kinematic_gain`` times: the
slope's lower noise lets the loop turn the tool faster there. It is used only where it holds:

- after the filter has settled: it starts afresh at each contact, after the force fell under
  the contact threshold, and after an edge's hold (``controller.edge_hold``), whose riser it
  does not sample;
- sliding (the filtered speed at least ``kinematic_min_speed``, full weight at twice that);
- in the direction the tool is told to go (the weight falls linearly in the cosine between
  the filtered direction and the command, from 1 at 0° to 0 at acos ``kinematic_min_cos``;
  at a raster's corner the filter lags the turn);
- below ``kinematic_max_slope``: a step, an impact or a force transient moves the tool along
  its axis for reasons other than the slope.

It assumes the pad's compression constant: a change of the force by ΔF moves the tool ΔF / k
along its axis (k: the pad's stiffness), which the slope cannot tell from a slope.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.scalar import clamp


class KinematicTilt(NamedTuple):
    """The dome centre's velocity (u_x, u_y, u_z) [m/s], tool frame, after the first and the
    second low-pass stage, and the samples taken since the filter started (at its first)."""

    first: tuple[float, float, float] = (0.0, 0.0, 0.0)
    second: tuple[float, float, float] = (0.0, 0.0, 0.0)
    samples: int = 0


NO_KINEMATIC_TILT = KinematicTilt()


def settle_samples(cutoff_hz: float, dt: float) -> int:
    """The samples after which the filter has forgotten the one it started at: four time
    constants of a stage (the start's share is then (1 + 4) e^-4, 9 %)."""
    return math.ceil(4.0 / (2.0 * math.pi * cutoff_hz) / dt)


def kinematic_update(
    state: KinematicTilt, u_x: float, u_y: float, u_z: float, coefficient: float
) -> KinematicTilt:
    """The filter after one sample of the centre's velocity [m/s]; ``coefficient`` is each
    stage's a in y += a (x − y) (``controller.alignment.lowpass_coefficient``)."""
    if state.samples == 0:
        sample = (u_x, u_y, u_z)
        return KinematicTilt(sample, sample, 1)
    a = coefficient
    f_x, f_y, f_z = state.first
    s_x, s_y, s_z = state.second
    f_x += a * (u_x - f_x)
    f_y += a * (u_y - f_y)
    f_z += a * (u_z - f_z)
    s_x += a * (f_x - s_x)
    s_y += a * (f_y - s_y)
    s_z += a * (f_z - s_z)
    return KinematicTilt((f_x, f_y, f_z), (s_x, s_y, s_z), state.samples + 1)


def fused_torques(
    state: KinematicTilt,
    tau_x: float,
    tau_y: float,
    lever: float,
    c_x: float,
    c_y: float,
    settle: int,
    min_speed: float,
    min_cos: float,
    max_slope: float,
    gain: float,
) -> tuple[float, float]:
    """The torques (τ_x, τ_y) [N·m] the alignment acts on: the filtered contact torques with
    their part along the path replaced by ``gain`` times the slope's (in torque units, times the
    ``lever`` R F [m·N]), where the gates of the module's docstring let it; else unchanged.
    (c_x, c_y): the commanded tangential velocity [m/s]; ``settle``: the samples the filter
    needs first (``settle_samples``)."""
    if lever <= 0.0 or state.samples < settle:
        return tau_x, tau_y
    u_x, u_y, u_z = state.second
    speed = math.hypot(u_x, u_y)
    weight = clamp((speed - min_speed) / min_speed, 0.0, 1.0)
    commanded = math.hypot(c_x, c_y)
    if weight <= 0.0 or commanded <= 0.0:
        return tau_x, tau_y
    h_x, h_y = u_x / speed, u_y / speed
    cos = (c_x * h_x + c_y * h_y) / commanded
    weight *= clamp((cos - min_cos) / (1.0 - min_cos), 0.0, 1.0)
    slope = u_z / speed
    if weight <= 0.0 or abs(slope) > max_slope:
        return tau_x, tau_y
    nu_x, nu_y = -tau_y / lever, tau_x / lever
    along = nu_x * h_x + nu_y * h_y
    step = weight * (gain * slope - along)
    nu_x += step * h_x
    nu_y += step * h_y
    return lever * nu_y, -lever * nu_x


__all__ = [
    "NO_KINEMATIC_TILT",
    "KinematicTilt",
    "fused_torques",
    "kinematic_update",
    "settle_samples",
]

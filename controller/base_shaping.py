"""Shaping of the operator's base command (paper section IV-A, eqs. 13-15), in this order:

1. per-DOF velocity saturation;
2. (13)-(14): if the base command would move the tool along its normal faster than v_zLim,
   scale the whole command by v_zLim/|ż|, which keeps the operator's direction;
2b. in contact, if the command would stretch the arm (the shoulder-to-contact distance growing
   at ṡ) faster than the room left, m = reach margin − ``reach_floor``, allows: m / ``reach_time``
   and √(2 a_s m), the braking curve step 3 can follow; then scale the whole command by that
   over ṡ: the arm comes to the floor of its reach and is never pulled straight, where it
   would leave the surface (an addition of ours: the paper
   leaves the reach to the operator; a stick slammed along a pipe pulled the tool off it);
3. (15): acceleration and deceleration limit, s_t = max(min(r_t, s_{t−1} + aΔt), s_{t−1} − aΔt).

Each step reports whether it acted. The deadman's stop (stale or released input,
``controller.deadman``) replaces step 3's comfort limit ``a_lim`` by the fixed stop deceleration,
applied even when step 3 is switched off, so the stop's duration is the same whatever the
comfort settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.errors import ParameterError
from controller.scalar import clamp


@dataclass(frozen=True, slots=True)
class BaseShapingParams:
    """Attributes:
    max_velocity: saturation of (v_x, v_y [m/s], ω [rad/s]), (3,).
    normal_speed_limit: v_zLim, tool-normal speed the base command may induce [m/s].
    acceleration_limit: a_lim per DOF (m/s², m/s², rad/s²), (3,).
    scale_normal: apply (13)-(14).
    limit_acceleration: apply (15).
    keep_reach: apply step 2b.
    reach_floor: the reach margin (max reach − shoulder-to-wrist distance) step 2b keeps [m].
    reach_time: the time constant of step 2b's approach to that floor [s].
    """

    max_velocity: tuple[float, float, float] = (0.3, 0.3, 0.4)
    normal_speed_limit: float = 0.02
    acceleration_limit: tuple[float, float, float] = (0.25, 0.25, 0.5)
    scale_normal: bool = True
    limit_acceleration: bool = True
    keep_reach: bool = True
    reach_floor: float = 0.03
    reach_time: float = 0.5

    def __post_init__(self) -> None:
        for name in ("max_velocity", "acceleration_limit"):
            if len(getattr(self, name)) != 3:
                raise ParameterError(
                    f"base.{name} = {getattr(self, name)!r}: expected 3 values (x, y, yaw)"
                )
        for i, v in enumerate(self.max_velocity):
            if not 0.0 <= v <= 1.5:
                raise ParameterError(f"base.max_velocity[{i}] = {v} must be in [0, 1.5]")
        if not 0.0 < self.normal_speed_limit <= 1.0:
            raise ParameterError(
                f"base.normal_speed_limit = {self.normal_speed_limit} m/s must be in (0, 1]"
            )
        for i, a in enumerate(self.acceleration_limit):
            if not 0.0 < a <= 3.0:
                raise ParameterError(f"base.acceleration_limit[{i}] = {a} must be in (0, 3]")
        for name in ("scale_normal", "limit_acceleration", "keep_reach"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"base.{name} = {getattr(self, name)!r} must be true or false")
        if not 0.0 <= self.reach_floor <= 0.2:
            raise ParameterError(f"base.reach_floor = {self.reach_floor} m must be in [0, 0.2]")
        if not 0.05 <= self.reach_time <= 10.0:
            raise ParameterError(f"base.reach_time = {self.reach_time} s must be in [0.05, 10]")


class ShapedBase(NamedTuple):
    """The shaped base command and what acted on it.

    Attributes:
        velocity: the command sent (v_x, v_y, ω) in base_link, (3,).
        saturated: step 1 clipped at least one DOF.
        normal_scale: the factor of step 2 (1.0 when it did not act).
        induced_normal_speed: ż the saturated command would induce [m/s].
        acceleration_limited: step 3 acted.
        reach_scale: the factor of step 2b (1.0 when it did not act).
    """

    velocity: np.ndarray
    saturated: bool
    normal_scale: float
    induced_normal_speed: float
    acceleration_limited: bool
    reach_scale: float = 1.0


def saturate(v: np.ndarray, v_max: np.ndarray) -> tuple[np.ndarray, bool]:
    """Per-DOF clip to ±v_max."""
    out = np.minimum(np.maximum(v, -v_max), v_max)
    return out, not np.array_equal(out, v)


def normal_scale(v: np.ndarray, normal_row: np.ndarray, limit: float) -> tuple[float, float]:
    """Eqs. (13)-(14). Returns (scale factor, induced tool-normal speed ż [m/s]).

    Args:
        v: base command (3,).
        normal_row: tool-z row of the base columns of J, the ż each unit base rate induces, (3,).
        limit: v_zLim [m/s].
    """
    z_dot = float(normal_row @ v)
    if abs(z_dot) <= limit:
        return 1.0, z_dot
    return limit / abs(z_dot), z_dot


def limit_acceleration(
    target: np.ndarray, previous: np.ndarray, a_lim: np.ndarray, dt: float
) -> tuple[np.ndarray, bool]:
    """Eq. (15) per DOF."""
    step = a_lim * dt
    out = np.maximum(np.minimum(target, previous + step), previous - step)
    return out, not np.array_equal(out, target)


def shape_base_command(
    command: np.ndarray,
    previous: np.ndarray,
    normal_row: np.ndarray,
    params: BaseShapingParams,
    dt: float,
    near_surface: bool = True,
    stop: tuple[float, float, float] | None = None,
    reach: tuple[float, tuple[float, float, float]] | None = None,
) -> ShapedBase:
    """Applies steps 1-3 to the operator's base command (3,), given the last shaped one (3,).

    ``reach``: (reach margin [m], ``Dexterity.stretch_row``) in contact, for step 2b; None (or
    a margin not known yet) skips it.

    ``near_surface`` False (free space: idle, retract) skips step 2, which only matters in contact.
    ``stop``: the deadman's stop decelerations (m/s², m/s², rad/s²) to use in step 3 instead of
    ``acceleration_limit``, whether or not ``limit_acceleration`` is on (the command is then
    zero); the result stays within ``max_velocity`` even if the last command did not.
    Written on plain floats: it runs every tick and numpy's per-call cost dominates at size 3.
    """
    v_max = params.max_velocity
    c = command.tolist()
    v = [clamp(c[i], -v_max[i], v_max[i]) for i in range(3)]
    saturated = v != c
    n = normal_row.tolist()
    z_dot = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
    scale = 1.0
    if params.scale_normal and near_surface and abs(z_dot) > params.normal_speed_limit:
        scale = params.normal_speed_limit / abs(z_dot)
        v = [x * scale for x in v]
    reach_scale = 1.0
    if params.keep_reach and reach is not None and math.isfinite(reach[0]):
        margin, row = reach
        stretching = row[0] * v[0] + row[1] * v[1] + row[2] * v[2]
        room = max(margin - params.reach_floor, 0.0)
        # The slower of the exponential approach and a braking curve step 3 can follow with
        # room to spare: the stretching rate falls at half a_s = min(a_x, a_y) |row_xy|.
        a = params.acceleration_limit
        braking = 0.5 * min(a[0], a[1]) * math.hypot(row[0], row[1])
        allowed = min(room / params.reach_time, math.sqrt(2.0 * braking * room))
        if stretching > allowed:
            reach_scale = allowed / stretching
            v = [x * reach_scale for x in v]
    limited = False
    a = stop if stop is not None else params.acceleration_limit
    if stop is not None or params.limit_acceleration:
        prev = previous.tolist()
        target = v
        v = [clamp(target[i], prev[i] - a[i] * dt, prev[i] + a[i] * dt) for i in range(3)]
        if stop is not None:  # from a last command beyond a bound since lowered: not slower
            v = [clamp(v[i], -v_max[i], v_max[i]) for i in range(3)]
        limited = v != target
    return ShapedBase(
        velocity=np.array(v),
        saturated=saturated,
        normal_scale=scale,
        induced_normal_speed=z_dot,
        acceleration_limited=limited,
        reach_scale=reach_scale,
    )

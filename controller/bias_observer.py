"""Drift of the F/T sensor's lateral force bias, observed in contact from the dome pad's geometry.

A tare removes the sensor's bias once, before contact; strain-gauge sensors then drift (the
simulated UR5e's force bias walks by 0.02 N/√s). A lateral force bias b reaches the contact
torques through the sensor-to-contact lever L (0.16 m): τ_x += L b_y, τ_y −= L b_x, and the
alignment (eq. 8), which drives those torques to zero, then holds the tool tilted by about
L b / (F R): 0.1 N of drift is 0.7° of tilt for the 0.05 m dome at 25 N. Nothing in the torques
alone tells a drift from a tilt.

The dome tells them apart. Pressed with a normal force along the surface normal n, it touches
where its sphere faces n, so the normal force's moment about the pad tip is R times its lateral
part: τ_x = R F_y, τ_y = −R F_x, whatever the tilt. Hence, in the contact frame (z along the
tool, toward the surface),

    q = (F_x + τ_y / R,  F_y − τ_x / R) = F_friction + (1 − L/R) b

is free of the tilt. Sliding friction opposes the tool's motion, F_friction = −μ F v̂, so while
the tool slides, q is a linear regression on (−F v̂_x, −F v̂_y) with unknowns μ and
β = (1 − L/R) b; a raster's back-and-forth passes, a spiral or an operator's strokes separate
them. The normal equations are kept as exponentially weighted sums (forgetting time
``memory_s``) and solved every ``solve_every`` ticks with a small ridge toward β = 0, so that
motion in one direction only leaves the bias at zero rather than blaming it for friction.

This assumes a coaxial dome pad, a contact force along the normal plus Coulomb-like friction,
and pad radius R and lever L from the description. Off by default where the tool is not coaxial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.errors import ParameterError
from controller.scalar import clamp


@dataclass(frozen=True, slots=True)
class BiasObserverParams:
    """Attributes:
    enabled: correct the contact torques by the observed lateral force drift.
    memory_s: forgetting time of the regression [s].
    min_speed: tangential speed below which no sample is taken (friction is then unknown) [m/s].
    max_bias: bound on each axis of the corrected drift [N].
    ridge: weight of the prior β = 0, in samples' worth of a unit regressor [-].
    solve_every: ticks between two solves of the 3 × 3 normal equations.
    max_rate: bound on how fast the corrected drift may change [N/s] (a strain-gauge drift is
        slow; an impact or a stick-slip burst that fools the regression is not).
    """

    enabled: bool = True
    memory_s: float = 20.0
    min_speed: float = 0.01
    max_bias: float = 2.0
    ridge: float = 500.0
    solve_every: int = 50
    max_rate: float = 0.05

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError(f"bias_observer.enabled = {self.enabled!r} must be true or false")
        if not 1.0 <= self.memory_s <= 3600.0:
            raise ParameterError(f"bias_observer.memory_s = {self.memory_s} s must be in [1, 3600]")
        if not 0.0 < self.min_speed <= 1.0:
            raise ParameterError(
                f"bias_observer.min_speed = {self.min_speed} m/s must be in (0, 1]"
            )
        if not 0.0 <= self.max_bias <= 20.0:
            raise ParameterError(f"bias_observer.max_bias = {self.max_bias} N must be in [0, 20]")
        if not 0.0 <= self.ridge <= 1e6:
            raise ParameterError(f"bias_observer.ridge = {self.ridge} must be in [0, 1e6]")
        if not 0.0 < self.max_rate <= 10.0:
            raise ParameterError(f"bias_observer.max_rate = {self.max_rate} N/s must be in (0, 10]")
        if (
            isinstance(self.solve_every, bool)
            or not isinstance(self.solve_every, int)
            or not 1 <= self.solve_every <= 5000
        ):
            raise ParameterError(
                f"bias_observer.solve_every = {self.solve_every!r} must be an integer in [1, 5000]"
            )


class BiasObserverState(NamedTuple):
    """Exponentially weighted normal equations of q = [−F v̂_x, 1, 0; −F v̂_y, 0, 1] (μ, β_x, β_y)
    (the symmetric S = Σ φ φᵀ by its entries, r = Σ φ q), the weight collected, and the
    estimate: the lateral force drift (b_x, b_y) [N] in the contact frame and μ."""

    s_mm: float = 0.0
    s_mx: float = 0.0
    s_my: float = 0.0
    s_w: float = 0.0  # both Σ 1·1 of the x row and of the y row (same weights)
    r_m: float = 0.0
    r_x: float = 0.0
    r_y: float = 0.0
    due: int = 0
    b_x: float = 0.0
    b_y: float = 0.0
    mu: float = 0.0


def observe(
    s: BiasObserverState,
    wrench_contact: np.ndarray,
    v_x: float,
    v_y: float,
    press: float,
    lever: float,
    pad_radius: float,
    forget: float,
    dt: float,
    params: BiasObserverParams,
) -> BiasObserverState:
    """One tick: the raw contact wrench (6,) (contact frame, before any drift correction),
    the tool's measured tangential velocity (v_x, v_y) [m/s] (measured, not commanded: at a
    reversal the friction follows the real motion), the pressing force [N], the sensor-to-
    contact lever L [m], the pad radius R [m], the forgetting factor (1 − dt/memory) and the
    control period dt [s]."""
    due = s.due - 1
    speed = math.hypot(v_x, v_y)
    if speed >= params.min_speed and press > 0.0:
        w = wrench_contact.tolist()
        q_x = w[0] + w[4] / pad_radius
        q_y = w[1] - w[3] / pad_radius
        m_x, m_y = -press * v_x / speed, -press * v_y / speed
        g = 1.0 - forget
        # One construction (a named tuple's _replace goes through keywords and a dict).
        s = BiasObserverState(
            forget * s.s_mm + g * (m_x * m_x + m_y * m_y),
            forget * s.s_mx + g * m_x,
            forget * s.s_my + g * m_y,
            forget * s.s_w + g,
            forget * s.r_m + g * (m_x * q_x + m_y * q_y),
            forget * s.r_x + g * q_x,
            forget * s.r_y + g * q_y,
            due,
            s.b_x,
            s.b_y,
            s.mu,
        )
        if due > 0:
            return s
    elif due > 0:
        return s._replace(due=due)
    return _solve(s, lever, pad_radius, forget, dt, params)


def _solve(
    s: BiasObserverState,
    lever: float,
    pad_radius: float,
    forget: float,
    dt: float,
    params: BiasObserverParams,
) -> BiasObserverState:
    if s.s_w <= 0.0:
        return s._replace(due=params.solve_every)
    # The ridge counts as that many samples of the prior β = 0, on the same exponential scale.
    ridge = params.ridge * (1.0 - forget)
    S = np.array(
        (
            (s.s_mm, s.s_mx, s.s_my),
            (s.s_mx, s.s_w + ridge, 0.0),
            (s.s_my, 0.0, s.s_w + ridge),
        )
    )
    r = np.array((s.r_m, s.r_x, s.r_y))
    try:
        mu, beta_x, beta_y = np.linalg.solve(S, r).tolist()
    except np.linalg.LinAlgError:
        return s._replace(due=params.solve_every)
    scale = 1.0 - lever / pad_radius  # β = (1 − L/R) b
    if scale == 0.0:
        return s._replace(due=params.solve_every)
    lim = params.max_bias
    step = params.max_rate * params.solve_every * dt
    b_x = clamp(beta_x / scale, -lim, lim)
    b_y = clamp(beta_y / scale, -lim, lim)
    b_x = clamp(b_x, s.b_x - step, s.b_x + step)
    b_y = clamp(b_y, s.b_y - step, s.b_y + step)
    return s._replace(due=params.solve_every, b_x=b_x, b_y=b_y, mu=mu)


def torque_correction(s: BiasObserverState, lever: float) -> tuple[float, float]:
    """What the drift adds to the contact torques (τ_x, τ_y) [N·m]: subtract it."""
    return lever * s.b_y, -lever * s.b_x

"""On-line estimate of how fast the surface normal turns under the moving tool (a feed-forward for
the torque alignment of eq. 8).

Sliding at tangential velocity v over a curved surface, the tool must turn at φ̇* = A v to stay
perpendicular (A is the surface's shape operator written in the tool's φ_x, φ_y coordinates:
0 on a plane, ±1/r across a cylinder of radius r). Eq. (8) alone turns the tool only once a
torque has built up, so it lags the curvature by φ̇*/(K F R); raising K to cut that lag lets the
F/T noise in. This module learns the curvature from what the tool actually did:

    ψ̇ = φ̇ + d/dt (τ / (F R))

(the rate the tool turned, measured from the joint speeds, plus the change of the remaining
misalignment that the dome pad of radius R pressed with F reports as torque τ = F R (ψ − φ)),
by recursive least squares with forgetting. Both sides go through the same two-stage low-pass as
the torques, so the filter's lag cancels. The estimate is a full 2 × 2 map: what a raster's
step-over (across a pipe) needs was learned on the step-overs before it and is kept while the
passes (along the pipe) run, since least squares moves it only in the directions the tool moves.

The dome touches where the surface's normal through its centre meets it, so the normal at the
contact, ψ, turns with the dome's *centre*, not with its tip: ψ̇ = B u, u = v + R J φ̇ the
centre's velocity (turning the tool about its tip swings the centre, R behind it, by R J φ̇,
J = [[0, −1], [1, 0]]), B the shape operator of the surface the centre slides on (a cylinder of
r + R: B = ∓1/(r + R)). B is what is regressed, on the measured u. Keeping the misalignment
still takes φ̇ = ψ̇ = B (v + R J φ̇), so

    A = (I − R B J)⁻¹ B,

and eq. (8)'s own loop is slowed by the same coupling: the misalignment changes by
(I − R B J) φ̇ for a turn φ̇, half of it on a pipe of the dome's radius (and more than all of it
in a bowl). ``coupling`` gives M = (I − R B J)⁻¹; the feed-forward is M B v and the torque term is
turned by M too. Regressed on v alone, the estimate of A sat below 1/r while the tool lagged
(the misalignment's change then carries only r / (r + R) of the tool's turning).

Everything is plain floats: this runs every control tick.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.scalar import clamp

# RLS covariance bound: a fresh direction is learned within ~0.1 s of sliding at 0.05 m/s, and
# P cannot grow beyond it while a direction goes unexcited (a hundred times its steady value
# dt / (memory v²) = 0.1 at 0.05 m/s, so one noisy sample cannot throw A far).
_P_MAX = 10.0
# Innovations are clipped here (Huber): φ̇* is a derivative of filtered torques, and a stick-slip
# burst at a reversal or an impact would otherwise be learned as curvature [rad/s].
_INNOVATION_CLIP = 0.3


class CurvatureState(NamedTuple):
    """[[a11, a12], [a21, a22]] maps the regressor (u_x, u_y) [m/s] to the normal's turning
    (ψ̇_x, ψ̇_y) [rad/s] (the tracker regresses on the dome centre's velocity: this is B);
    p11, p12, p22 the symmetric RLS covariance; the rest the two low-pass stages of the
    regressor and of the tool's turning."""

    a11: float = 0.0
    a12: float = 0.0
    a21: float = 0.0
    a22: float = 0.0
    p11: float = _P_MAX
    p12: float = 0.0
    p22: float = _P_MAX
    v1x: float = 0.0
    v1y: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    w1x: float = 0.0
    w1y: float = 0.0
    wx: float = 0.0
    wy: float = 0.0


def curvature_update(
    s: CurvatureState,
    v_x: float,
    v_y: float,
    w_x: float,
    w_y: float,
    tau_rate_x: float,
    tau_rate_y: float,
    lever: float,
    a: float,
    forget: float,
    min_speed: float,
    max_curvature: float,
    radius: float = 0.0,
) -> CurvatureState:
    """One tick of the estimator.

    v_x, v_y: the velocity regressed on [m/s] (the tracker's: the dome centre's,
    ``centre_velocity``); w_x, w_y: the tool's measured rotation rate [rad/s];
    tau_rate_x, tau_rate_y: rate of change of the (two-stage filtered) contact torques
    [N·m/s]; lever: F R [N·m/rad] (≤ 0: no contact, no update); a: the low-pass coefficient of the
    torque filter; forget: the RLS forgetting factor (1 − dt/memory); min_speed: no update below
    the tip's filtered speed [m/s]; max_curvature: bound on each entry of the estimate [rad/m];
    radius: R [m] when (v_x, v_y) is the dome centre's velocity, which also moves when the tool
    only turns: the tip's speed is the centre's less R J φ̇ (``tip_speed``), and the surface does
    not turn under a tip that stays put.
    """
    v1x = s.v1x + a * (v_x - s.v1x)
    v1y = s.v1y + a * (v_y - s.v1y)
    vx = s.vx + a * (v1x - s.vx)
    vy = s.vy + a * (v1y - s.vy)
    w1x = s.w1x + a * (w_x - s.w1x)
    w1y = s.w1y + a * (w_y - s.w1y)
    wx = s.wx + a * (w1x - s.wx)
    wy = s.wy + a * (w1y - s.wy)
    a11, a12, a21, a22 = s.a11, s.a12, s.a21, s.a22
    p11, p12, p22 = s.p11, s.p12, s.p22
    tip_x, tip_y = vx + radius * wy, vy - radius * wx
    if lever > 0.0 and tip_x * tip_x + tip_y * tip_y >= min_speed * min_speed:
        # The filtered φ̇*: what the tool turned plus what its misalignment changed.
        y_x = wx + tau_rate_x / lever
        y_y = wy + tau_rate_y / lever
        pv1 = p11 * vx + p12 * vy
        pv2 = p12 * vx + p22 * vy
        den = forget + vx * pv1 + vy * pv2
        k1, k2 = pv1 / den, pv2 / den
        e_x = clamp(y_x - (a11 * vx + a12 * vy), -_INNOVATION_CLIP, _INNOVATION_CLIP)
        e_y = clamp(y_y - (a21 * vx + a22 * vy), -_INNOVATION_CLIP, _INNOVATION_CLIP)
        lim = max_curvature
        a11 = clamp(a11 + e_x * k1, -lim, lim)
        a12 = clamp(a12 + e_x * k2, -lim, lim)
        a21 = clamp(a21 + e_y * k1, -lim, lim)
        a22 = clamp(a22 + e_y * k2, -lim, lim)
        inv = 1.0 / forget
        p11 = min(_P_MAX, (p11 - k1 * pv1) * inv)
        p22 = min(_P_MAX, (p22 - k2 * pv2) * inv)
        bound = (p11 * p22) ** 0.5  # keep P positive semi-definite after the clamps
        p12 = clamp((p12 - k1 * pv2) * inv, -bound, bound)
    return CurvatureState(a11, a12, a21, a22, p11, p12, p22, v1x, v1y, vx, vy, w1x, w1y, wx, wy)


def feedforward_rates(s: CurvatureState, v_x: float, v_y: float) -> tuple[float, float]:
    """The estimate times (v_x, v_y) [m/s]: the normal's turning [rad/s] for that velocity."""
    return s.a11 * v_x + s.a12 * v_y, s.a21 * v_x + s.a22 * v_y


def tip_speed(s: CurvatureState, radius: float) -> float:
    """The tip's filtered tangential speed [m/s] from the estimator's filters of the centre's
    velocity and of the tool's turning (the filters are linear: v = u − R J φ̇ holds filtered)."""
    return math.hypot(s.vx + radius * s.wy, s.vy - radius * s.wx)


def centre_velocity(
    v_x: float, v_y: float, w_x: float, w_y: float, radius: float
) -> tuple[float, float]:
    """u = v + R J φ̇ [m/s]: the dome centre's tangential velocity, tool frame, for the tip's v
    [m/s] and the tool's turning φ̇ [rad/s] (the centre is R behind the tip, along −z)."""
    return v_x - radius * w_y, v_y + radius * w_x


# The least determinant of I − R B J the coupling is taken with: beyond it (a curve tighter than
# the estimate's bound allows, or noise) the plain rates are used.
_MIN_COUPLING_DET = 0.25

Matrix2 = tuple[float, float, float, float]
IDENTITY: Matrix2 = (1.0, 0.0, 0.0, 1.0)


def coupling(s: CurvatureState, radius: float) -> Matrix2:
    """M = (I − R B J)⁻¹ (row-major) for the estimate B of ``s`` and the dome radius R [m]."""
    m11, m12 = 1.0 - radius * s.a12, radius * s.a11
    m21, m22 = -radius * s.a22, 1.0 + radius * s.a21
    det = m11 * m22 - m12 * m21
    if det < _MIN_COUPLING_DET:
        return IDENTITY
    return m22 / det, -m12 / det, -m21 / det, m11 / det


def times(m: Matrix2, x: float, y: float) -> tuple[float, float]:
    """m (x, y) for a row-major 2 × 2 m."""
    return m[0] * x + m[1] * y, m[2] * x + m[3] * y


def centre_bound(curvature_max: float, radius: float) -> float:
    """The bound on B's entries [rad/m] that keeps A's within ``curvature_max`` on a cylinder:
    1/(r + R) for the smallest r = 1/curvature_max."""
    return curvature_max / (1.0 + radius * curvature_max)


def tool_curvature(s: CurvatureState, m: Matrix2) -> float:
    """The largest entry of A = M B [rad/m]: the tightest curve the tool has felt."""
    b = (s.a11, s.a12, s.a21, s.a22)
    a = (
        m[0] * b[0] + m[1] * b[2],
        m[0] * b[1] + m[1] * b[3],
        m[2] * b[0] + m[3] * b[2],
        m[2] * b[1] + m[3] * b[3],
    )
    return max(abs(x) for x in a)

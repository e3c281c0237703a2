"""On-line estimate of how fast the surface normal turns under the moving tool (a feed-forward for
the torque alignment of eq. 8).

Sliding at tangential velocity v over a curved surface, the tool must turn at φ̇* = A v to stay
perpendicular (A is the surface's shape operator written in the tool's φ_x, φ_y coordinates:
0 on a plane, ±1/r across a cylinder of radius r). Eq. (8) alone turns the tool only once a
torque has built up, so it lags the curvature by φ̇*/(K F R); raising K to cut that lag lets the
F/T noise in. This module learns A from what the tool actually did:

    φ̇* = φ̇ + d/dt (τ / (F R))

(the rate the tool turned, measured from the joint speeds, plus the change of the remaining
misalignment that the dome pad of radius R pressed with F reports as torque τ = F R (φ* − φ)),
by recursive least squares with forgetting, regressed on the measured sliding velocity v. Both
sides go through the same two-stage low-pass as the torques, so the filter's lag cancels.
The estimate is a full 2 × 2 map: what a raster's step-over (across a pipe) needs
was learned on the step-overs before it and is kept while the passes (along the pipe) run, since
least squares moves A only in the directions the tool is moving in.

Everything is plain floats: this runs every control tick.
"""

from __future__ import annotations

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
    """A = [[a11, a12], [a21, a22]] maps (v_x, v_y) [m/s] to (φ̇_x, φ̇_y) [rad/s]; p11, p12, p22
    the symmetric RLS covariance; the rest the two low-pass stages of v and of φ̇_cmd."""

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
) -> CurvatureState:
    """One tick of the estimator.

    v_x, v_y: the tool's measured tangential velocity [m/s]; w_x, w_y: its measured rotation rate
    [rad/s]; tau_rate_x, tau_rate_y: rate of change of the (two-stage filtered) contact torques
    [N·m/s]; lever: F R [N·m/rad] (≤ 0: no contact, no update); a: the low-pass coefficient of the
    torque filter; forget: the RLS forgetting factor (1 − dt/memory); min_speed: no update below
    this filtered speed [m/s]; max_curvature: bound on each entry of A [rad/m].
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
    if lever > 0.0 and vx * vx + vy * vy >= min_speed * min_speed:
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
    """φ̇* = A v [rad/s] for the tangential velocity commanded now [m/s]."""
    return s.a11 * v_x + s.a12 * v_y, s.a21 * v_x + s.a22 * v_y

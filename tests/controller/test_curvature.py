"""The alignment's curvature feed-forward (``controller.curvature``) on a raster over a pipe."""

from __future__ import annotations

import numpy as np
import pytest

from controller.alignment import (
    AlignmentParams,
    alignment_rates_xy,
    lowpass_coefficient,
    with_feedforward,
)
from controller.curvature import (
    IDENTITY,
    CurvatureState,
    centre_bound,
    centre_velocity,
    coupling,
    curvature_update,
    feedforward_rates,
    times,
    tool_curvature,
)
from controller.errors import ParameterError

DT = 0.002
LEVER = 25.0 * 0.05  # F R: 25 N on the 0.05 m dome [N·m/rad]
PIPE = np.array(((0.0, 0.0), (-4.0, 0.0)))  # φ̇_y = −v_x / 0.25 m: across a 0.5 m pipe


def raster_velocity(t: float) -> tuple[float, float]:
    """Passes along the pipe (tool y, ±0.05 m/s, 3 s), step-overs across it (tool x, 0.6 s)."""
    phase = t % 7.2
    if phase < 3.0:
        return 0.0, 0.05
    if phase < 3.6:
        return 0.05, 0.0
    if phase < 6.6:
        return 0.0, -0.05
    return 0.05, 0.0


def run(
    feedforward: bool,
    shape: np.ndarray = PIPE,
    seconds: float = 40.0,
    seed: int = 0,
    bounds: AlignmentParams | None = None,
) -> tuple[CurvatureState, np.ndarray]:
    """Eq. (8) with K = 1.5 closing the loop on a dome whose torque is F R (φ* − φ) plus white
    noise [N·m], its rates bounded as ``bounds`` says (none if None); returns the estimator's
    last state and the misalignment φ* − φ [rad] per tick."""
    rng = np.random.default_rng(seed)
    a = lowpass_coefficient(1.5, DT)
    forget = 1.0 - DT / 8.0
    target = np.zeros(2)  # φ*: the angles that would align the tool
    angle = np.zeros(2)
    f1, f2 = np.zeros(2), np.zeros(2)
    state = CurvatureState()
    errors = []
    for k in range(int(seconds / DT)):
        v = np.array(raster_velocity(k * DT))
        target += shape @ v * DT
        tau = LEVER * (target - angle) + rng.normal(0.0, 0.3, 2)
        f1 += a * (tau - f1)
        previous = f2.copy()
        f2 += a * (f1 - f2)
        w = 1.5 * f2
        if bounds is not None:
            w = np.array(alignment_rates_xy(f2[0], f2[1], 1.5, bounds))
        if feedforward:
            ff = feedforward_rates(state, v[0], v[1])
            if bounds is None:
                w = w + np.array(ff)
            else:
                w = np.array(with_feedforward(w[0], w[1], ff[0], ff[1], bounds))
            rate = (f2 - previous) / DT
            state = curvature_update(
                state, v[0], v[1], w[0], w[1], rate[0], rate[1], LEVER, a, forget, 0.01, 20.0
            )
        angle += w * DT
        errors.append(target - angle)
    return state, np.array(errors)


def test_the_estimate_finds_the_pipe_curvature_across_the_passes():
    state, _ = run(feedforward=True)
    estimate = np.array(((state.a11, state.a12), (state.a21, state.a22)))
    # Across the pipe (step-overs, 0.6 s of every 3.6 s) within 20 %; along it near zero.
    assert estimate[1, 0] == pytest.approx(-4.0, rel=0.2)
    assert abs(estimate[0, 0]) < 0.8 and abs(estimate[0, 1]) < 0.8 and abs(estimate[1, 1]) < 0.8


def test_feedforward_cuts_the_misalignment_at_the_step_overs():
    _, with_ff = run(feedforward=True)
    _, without = run(feedforward=False)
    last = slice(len(with_ff) // 2, None)  # after the estimate has settled
    peak_ff = np.abs(with_ff[last]).max()
    peak = np.abs(without[last]).max()
    rms_ff = np.sqrt(np.mean(with_ff[last] ** 2))
    rms = np.sqrt(np.mean(without[last] ** 2))
    assert peak_ff < 0.5 * peak
    assert rms_ff < 0.7 * rms


def test_the_rate_bound_follows_the_curvature_of_a_small_pipe():
    """Across a pipe of r = 0.05 m at 0.05 m/s the normal turns at 1 rad/s: a fixed 0.5 rad/s
    bound on the whole rate leaves the tool behind at every step-over, the torque term's bound
    with the feed-forward on top (within max_rate) keeps up once the curvature is learned."""
    small = np.array(((0.0, 0.0), (-20.0, 0.0)))
    fixed = AlignmentParams(feedback_rate=0.5, max_rate=0.5)
    scheduled = AlignmentParams(feedback_rate=0.5, max_rate=1.5)
    _, behind = run(feedforward=True, shape=small, bounds=fixed)
    _, keeps_up = run(feedforward=True, shape=small, bounds=scheduled)
    last = slice(len(behind) // 2, None)
    assert np.degrees(np.abs(behind[last]).max()) > 10.0
    assert np.degrees(np.abs(keeps_up[last]).max()) < 0.5 * np.degrees(np.abs(behind[last]).max())


def test_the_feedback_rate_is_within_the_maximum_rate():
    with pytest.raises(ParameterError, match=r"alignment.feedback_rate = 2.0 rad/s must be in"):
        AlignmentParams(feedback_rate=2.0, max_rate=1.5)


def test_a_plane_leaves_the_feedforward_near_zero():
    state, errors = run(feedforward=True, shape=np.zeros((2, 2)))
    assert max(abs(state.a11), abs(state.a12), abs(state.a21), abs(state.a22)) < 1.0
    # The feed-forward then adds at most 0.05 rad/s at 0.05 m/s: noise, not a bias.
    assert abs(errors[len(errors) // 2 :].mean()) < np.radians(0.3)


def test_no_update_without_contact_or_below_the_minimum_speed():
    def slide(speed: float, lever: float) -> CurvatureState:
        s = CurvatureState()
        for _ in range(2000):  # 4 s: the filtered speed long past min_speed
            s = curvature_update(s, speed, 0.0, 0.2, 0.0, 0.0, 0.0, lever, 0.02, 0.9995, 0.01, 20.0)
        return s

    assert slide(0.05, LEVER).a11 > 1.0  # the same input, pressing and sliding: learned
    assert slide(0.05, 0.0).a11 == 0.0  # lever 0: not pressing
    assert slide(0.005, LEVER).a11 == 0.0  # below min_speed


def test_the_estimate_is_bounded():
    s = CurvatureState()
    for _ in range(20000):
        s = curvature_update(s, 0.05, 0.0, 5.0, -5.0, 0.0, 0.0, LEVER, 0.5, 0.9995, 0.01, 3.0)
    assert abs(s.a11) <= 3.0 and abs(s.a21) <= 3.0


def run_on_dome(coupled: bool, seconds: float = 12.0) -> tuple[CurvatureState, np.ndarray]:
    """Around a pipe of r = 0.05 m, the dome of R = 0.05 m pressed on it: the normal at the
    contact turns with the dome's centre, ψ̇ = B (v + R J φ̇), B = −1/(r + R) for v_x on ψ_y.
    The tracker's way (``coupled``: regressed on the centre's velocity, rates through M) or the
    plain one (regressed on the tip's, no M). Returns the last state and the misalignment."""
    radius, b = 0.05, -1.0 / (0.05 + 0.05)
    a = lowpass_coefficient(1.5, DT)
    forget = 1.0 - DT / 8.0
    psi, angle = np.zeros(2), np.zeros(2)
    f1, f2 = np.zeros(2), np.zeros(2)
    w = np.zeros(2)
    state = CurvatureState()
    errors = []
    for k in range(int(seconds / DT)):
        v = np.array((0.04, 0.0)) if (k * DT) % 4.0 < 3.0 else np.zeros(2)
        u = centre_velocity(v[0], v[1], w[0], w[1], radius)
        psi += np.array((0.0, b * u[0])) * DT
        tau = LEVER * (psi - angle)
        f1 += a * (tau - f1)
        previous = f2.copy()
        f2 += a * (f1 - f2)
        m = coupling(state, radius) if coupled else IDENTITY
        w = np.array(times(m, *(1.5 * f2))) + np.array(times(m, *feedforward_rates(state, *v)))
        rate = (f2 - previous) / DT
        regressor = u if coupled else (v[0], v[1])
        state = curvature_update(
            state,
            regressor[0],
            regressor[1],
            w[0],
            w[1],
            rate[0],
            rate[1],
            LEVER,
            a,
            forget,
            0.01,
            centre_bound(20.0, radius) if coupled else 20.0,
            radius if coupled else 0.0,
        )
        angle += w * DT
        errors.append(psi - angle)
    return state, np.array(errors)


def test_on_a_pipe_of_the_domes_radius_the_centres_curvature_is_learned_and_kept_up_with():
    coupled, with_m = run_on_dome(coupled=True)
    plain, without = run_on_dome(coupled=False)
    # The tool must turn at v / r (20 rad/m); the centre's surface turns at 1 / (r + R).
    assert coupled.a21 == pytest.approx(-10.0, rel=0.15)
    assert tool_curvature(coupled, coupling(coupled, 0.05)) == pytest.approx(20.0, rel=0.15)
    last = slice(len(with_m) // 2, None)  # the third and fourth slide
    rms_m = np.sqrt(np.mean(with_m[last] ** 2))
    rms = np.sqrt(np.mean(without[last] ** 2))
    assert rms_m < 0.6 * rms

"""The F/T lateral force drift observer (``controller.bias_observer``) on synthetic contact
wrenches built from the dome's geometry: normal force along a wandering normal, Coulomb friction
against the sliding, a constant drift, and the UR5e's noise."""

from __future__ import annotations

import numpy as np
import pytest

from controller.bias_observer import (
    BiasObserverParams,
    BiasObserverState,
    observe,
    torque_correction,
)
from controller.errors import ParameterError

DT, R, L, F, MU = 0.002, 0.05, 0.158, 25.0, 0.3


def wrench(tilt: np.ndarray, v: np.ndarray, drift: np.ndarray, rng) -> np.ndarray:
    """Contact-frame wrench (6,) on a dome of radius R, L from the sensor: z toward the surface."""
    n_lat = -F * np.sin(tilt)  # lateral part of the normal force
    speed = np.hypot(*v)
    friction = -MU * F * v / speed if speed > 1e-9 else np.zeros(2)
    fx, fy = n_lat + friction + drift
    tx = R * n_lat[1] + L * drift[1]
    ty = -R * n_lat[0] - L * drift[0]
    noise = np.concatenate((rng.normal(0, 1.75, 3), rng.normal(0, 0.1, 3)))
    return np.array((fx, fy, -F, tx, ty, 0.0)) + noise


DEFAULTS = BiasObserverParams()


def run(velocity, drift, seconds=60.0, seed=0, params=DEFAULTS):
    rng = np.random.default_rng(seed)
    forget = 1.0 - DT / params.memory_s
    state = BiasObserverState()
    tilt = np.zeros(2)
    for k in range(int(seconds / DT)):
        tilt = 0.999 * tilt + rng.normal(0, 0.002, 2)  # a tilt that wanders by ~2°
        v = np.asarray(velocity(k * DT))
        w = wrench(tilt, v, drift, rng)
        state = observe(state, w, v[0], v[1], F, L, R, forget, DT, params)
    return state


def raster(t: float) -> tuple[float, float]:
    phase = t % 7.2
    return (
        (0.0, 0.05)
        if phase < 3.0
        else (0.05, 0.0)
        if phase < 3.6
        else ((0.0, -0.05) if phase < 6.6 else (0.05, 0.0))
    )


def test_a_raster_separates_the_drift_from_friction_and_tilt():
    drift = np.array((0.15, -0.10))
    state = run(raster, drift)
    assert state.b_x == pytest.approx(drift[0], abs=0.03)
    assert state.b_y == pytest.approx(drift[1], abs=0.03)
    assert state.mu == pytest.approx(MU, abs=0.02)


def test_without_drift_the_estimate_stays_near_zero():
    state = run(raster, np.zeros(2))
    assert abs(state.b_x) < 0.03 and abs(state.b_y) < 0.03


def test_sliding_one_way_leaves_that_axis_to_friction():
    """Along +x only, a drift on x is indistinguishable from friction: the ridge keeps it out
    of the correction (no false tilt); y, with no friction, is still found."""
    state = run(lambda t: (0.05, 0.0), np.array((0.15, -0.10)))
    assert abs(state.b_x) < 0.05
    assert state.b_y == pytest.approx(-0.10, abs=0.04)


def test_the_correction_removes_what_a_force_bias_adds_in_the_wrench_chain():
    """Against ``controller.wrench.contact_wrench`` itself (the compressed pad's tip)."""
    from controller.configuration import RobotModel
    from controller.wrench import IDENTITY, contact_wrench

    tool = RobotModel().tool
    reading = np.array((0.0, 0.0, -25.0 + 0.0, 0.0, 0.0, 0.0))  # pressing 25 N, tool0 = odom
    drift = np.array((0.2, -0.1, 0.0, 0.0, 0.0, 0.0))
    R = np.eye(3)
    chain = contact_wrench(reading, np.zeros(6), R, IDENTITY, tool)
    clean = chain.wrench_contact
    drifted = contact_wrench(reading + drift, np.zeros(6), R, IDENTITY, tool).wrench_contact
    depth = min(chain.press_force / tool.pad_stiffness, tool.pad_travel)
    lever = float(tool.contact_tool0[2]) - depth
    c_x, c_y = torque_correction(BiasObserverState(b_x=0.2, b_y=-0.1), lever)
    assert (c_x, c_y) == pytest.approx((drifted - clean)[3:5], abs=1e-9)
    assert abs(c_x) > 0.01 and abs(c_y) > 0.01


def test_the_estimate_moves_no_faster_than_its_rate_bound():
    params = BiasObserverParams(max_rate=0.01)
    state = run(raster, np.array((1.0, 1.0)), seconds=10.0, params=params)
    assert abs(state.b_x) <= 0.01 * 10.0 + 1e-9 and abs(state.b_y) <= 0.01 * 10.0 + 1e-9


def test_no_sample_while_still():
    state = run(lambda t: (0.0, 0.0), np.array((0.3, 0.3)), seconds=2.0)
    assert (state.b_x, state.b_y, state.s_w) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("memory_s", 0.0),
        ("min_speed", 0.0),
        ("max_bias", -1.0),
        ("solve_every", 0),
        ("max_rate", 0.0),
        ("enabled", 1),
    ],
)
def test_bad_parameters_are_refused_by_name(field, value):
    with pytest.raises(ParameterError, match=f"bias_observer.{field}"):
        BiasObserverParams(**{field: value})

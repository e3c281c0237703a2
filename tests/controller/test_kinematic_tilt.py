"""The slope the tool's motion reads (``controller.kinematic_tilt``): what it measures on a tilted
plane, the gates that keep it out, its filter and its parameters' checks. Fed by hand: no world."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest

from controller.alignment import AlignmentParams, alignment_rates_xy, lowpass_coefficient
from controller.errors import ParameterError
from controller.kinematic_tilt import (
    NO_KINEMATIC_TILT,
    KinematicTilt,
    fused_torques,
    kinematic_update,
    settle_samples,
)

DT = 0.002
LEVER = 0.05 * 25.0  # R F: a 5 cm dome at 25 N
GATES: dict[str, Any] = {
    "settle": 0,
    "min_speed": 0.02,
    "min_cos": 0.7,
    "max_slope": 0.15,
    "gain": 1.0,
}


def sliding(nu: tuple[float, float], heading: float, speed: float) -> tuple[float, float, float]:
    """The centre's velocity (tool frame) of a dome sliding at ``speed`` on a plane whose
    outward normal is (ν_x, ν_y, −1) normalised, along the plane's tangent whose projection on
    the tool's x-y plane points at ``heading`` [rad]."""
    n = np.array((nu[0], nu[1], -1.0)) / math.hypot(nu[0], nu[1], 1.0)
    t = np.array((math.cos(heading), math.sin(heading), 0.0)) * speed
    t[2] = -(n[0] * t[0] + n[1] * t[1]) / n[2]  # in the plane: u · n = 0
    return float(t[0]), float(t[1]), float(t[2])


def settled(u: tuple[float, float, float], ticks: int = 2000) -> KinematicTilt:
    a = lowpass_coefficient(2.0, DT)
    state = NO_KINEMATIC_TILT
    for _ in range(ticks):
        state = kinematic_update(state, *u, a)
    return state


def misalignment(tau: tuple[float, float]) -> tuple[float, float]:
    """ν from torques, as the module reads them: (−τ_y, τ_x) / (R F)."""
    return -tau[1] / LEVER, tau[0] / LEVER


@pytest.mark.parametrize("heading", [0.0, 0.7, math.pi / 2, 2.5, -2.0])
def test_on_a_tilted_plane_the_slope_is_the_misalignment_along_the_path(heading: float) -> None:
    nu = (0.06, -0.04)  # the tool 4.1° off the normal
    speed = 0.05
    state = settled(sliding(nu, heading, speed))
    c = (speed * math.cos(heading), speed * math.sin(heading))
    # No torque felt at all: along the path the slope gives ν, across it nothing is known.
    got = misalignment(fused_torques(state, 0.0, 0.0, LEVER, *c, **GATES))
    h = np.array((math.cos(heading), math.sin(heading)))
    along = float(np.dot(nu, h))
    assert np.dot(got, h) == pytest.approx(along, rel=2e-3)
    assert got[0] * -h[1] + got[1] * h[0] == pytest.approx(0.0, abs=1e-9)


def test_across_the_path_the_torques_stay_and_the_gain_scales_the_slope() -> None:
    nu = (0.05, 0.02)
    state = settled(sliding(nu, 0.0, 0.04))  # along tool x
    tau = (0.03, -0.01)  # whatever the torques say
    got = misalignment(fused_torques(state, *tau, LEVER, 0.04, 0.0, **{**GATES, "gain": 2.0}))
    assert got[0] == pytest.approx(2.0 * nu[0], rel=2e-3)  # along x: twice the slope
    assert got[1] == pytest.approx(misalignment(tau)[1])  # across: the torques' own


def test_the_fused_torques_turn_the_tool_back_to_the_normal() -> None:
    """Under eq. (8), φ̇ = K τ, and ν̇ = (φ̇_y, −φ̇_x) for the tool turning: ν shrinks."""
    params = AlignmentParams()
    for heading in np.linspace(-math.pi, math.pi, 9):
        nu = (0.04 * math.cos(1.3 * heading), -0.03)
        state = settled(sliding(nu, heading, 0.05))
        c = (0.05 * math.cos(heading), 0.05 * math.sin(heading))
        tau = fused_torques(state, 0.0, 0.0, LEVER, *c, **GATES)
        w_x, w_y = alignment_rates_xy(*tau, 1.5, params)
        along = nu[0] * math.cos(heading) + nu[1] * math.sin(heading)
        assert (nu[0] * w_y - nu[1] * w_x) == pytest.approx(
            -1.5 * LEVER * along * along, rel=1e-2, abs=1e-12
        )


def gated(state: KinematicTilt, c: tuple[float, float], lever: float = LEVER) -> tuple:
    tau = (0.02, -0.03)
    return fused_torques(state, *tau, lever, *c, **GATES), tau


def test_below_the_least_speed_or_without_a_command_the_torques_are_unchanged() -> None:
    slow = settled(sliding((0.05, 0.0), 0.0, 0.019))
    got, tau = gated(slow, (0.019, 0.0))
    assert got == tau
    fast = settled(sliding((0.05, 0.0), 0.0, 0.05))
    got, tau = gated(fast, (0.0, 0.0))
    assert got == tau


def test_the_weight_ramps_from_the_least_speed_to_twice_it() -> None:
    """Halfway, the reading along the path is half the slope's, half the torques' own."""
    nu = (0.05, 0.0)
    state = settled(sliding(nu, 0.0, 0.03))  # halfway from 0.02 to 0.04
    tau = (0.0, -0.02 * LEVER)  # the torques read ν_x = 0.02
    got = misalignment(fused_torques(state, *tau, LEVER, 0.03, 0.0, **GATES))
    assert got[0] == pytest.approx(0.5 * nu[0] + 0.5 * 0.02, rel=2e-3)


@pytest.mark.parametrize(("cos", "weight"), [(1.0, 1.0), (0.85, 0.5), (0.69, 0.0), (0.0, 0.0)])
def test_the_weight_falls_with_the_cosine_to_the_commanded_direction(
    cos: float, weight: float
) -> None:
    nu = (0.05, 0.0)
    state = settled(sliding(nu, 0.0, 0.05))  # along tool x
    sin = math.sqrt(1.0 - cos * cos)
    got = misalignment(fused_torques(state, 0.0, 0.0, LEVER, 0.05 * cos, 0.05 * sin, **GATES))
    assert got[0] == pytest.approx(weight * nu[0], rel=2e-3, abs=1e-12)


def test_off_the_commanded_direction_or_too_steep_the_torques_are_unchanged() -> None:
    state = settled(sliding((0.05, 0.0), 0.0, 0.05))
    got, tau = gated(state, (0.0, 0.05))  # told to go across: a corner the filter lags
    assert got == tau
    steep = settled(sliding((0.2, 0.0), 0.0, 0.05))  # 11°: a step, not a slope
    got, tau = gated(steep, (0.05, 0.0))
    assert got == tau
    got, tau = gated(state, (0.05, 0.0), lever=0.0)  # not pressing
    assert got == tau
    got, tau = gated(NO_KINEMATIC_TILT, (0.05, 0.0))  # nothing sampled yet
    assert got == tau


def test_until_the_filter_has_settled_the_torques_are_unchanged() -> None:
    settle = settle_samples(2.0, DT)
    assert settle == math.ceil(4.0 / (2.0 * math.pi * 2.0) / DT)  # 0.32 s at 2 Hz
    young = settled(sliding((0.05, 0.0), 0.0, 0.05), ticks=settle - 1)
    tau = (0.02, -0.03)
    gates = {**GATES, "settle": settle}
    assert fused_torques(young, *tau, LEVER, 0.05, 0.0, **gates) == tau
    grown = kinematic_update(young, *sliding((0.05, 0.0), 0.0, 0.05), 0.1)
    assert grown.samples == settle
    assert fused_torques(grown, *tau, LEVER, 0.05, 0.0, **gates) != tau


def test_the_filter_starts_at_its_first_sample_and_follows_two_stages() -> None:
    a = lowpass_coefficient(2.0, DT)
    state = kinematic_update(NO_KINEMATIC_TILT, 0.01, 0.02, 0.003, a)
    assert state.samples == 1 and state.first == state.second == (0.01, 0.02, 0.003)
    state = kinematic_update(state, 0.03, 0.02, 0.003, a)
    assert state.first[0] == pytest.approx(0.01 + a * 0.02)
    assert state.second[0] == pytest.approx(0.01 + a * a * 0.02)
    for _ in range(int(1.0 / DT)):  # 1 s: 12 time constants of a 2 Hz stage
        state = kinematic_update(state, 0.03, 0.02, 0.003, a)
    assert state.second[0] == pytest.approx(0.03, rel=1e-4)


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("kinematic", 1, "true or false"),
        ("kinematic_cutoff_hz", 0.0, "[0.1, 100]"),
        ("kinematic_gain", -1.0, "[0, 10]"),
        ("kinematic_gain", math.nan, "[0, 10]"),
        ("kinematic_min_speed", 0.0, "[0.001, 1]"),
        ("kinematic_max_slope", 1.5, "[0, 1]"),
        ("kinematic_min_cos", 1.0, "[-1, 1)"),
    ],
)
def test_bad_kinematic_parameters_name_the_field_and_what_is_allowed(
    field: str, value: object, allowed: str
) -> None:
    with pytest.raises(ParameterError, match=rf"alignment\.{field} = .*{re.escape(allowed)}"):
        AlignmentParams(**{field: value})  # type: ignore[arg-type]


def test_the_defaults_are_the_documented_ones() -> None:
    p = AlignmentParams()
    assert (
        p.kinematic,
        p.kinematic_cutoff_hz,
        p.kinematic_gain,
        p.kinematic_min_speed,
        p.kinematic_min_cos,
        p.kinematic_max_slope,
    ) == (True, 2.0, 1.75, 0.02, 0.7, 0.1)

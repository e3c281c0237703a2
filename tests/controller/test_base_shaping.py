"""Base command shaping: saturation, eqs. (13)-(14) normal-speed scaling, eq. (15) smoothing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.base_shaping import (
    BaseShapingParams,
    limit_acceleration,
    normal_scale,
    saturate,
    shape_base_command,
)
from controller.errors import ParameterError

vec3 = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.array)


@given(st.lists(vec3, min_size=2, max_size=60))
def test_smoothed_command_never_changes_faster_than_the_acceleration_limit(targets):
    a_lim, dt = np.array([0.25, 0.25, 0.5]), 0.002
    s = np.zeros(3)
    for r in targets:
        s_next, _ = limit_acceleration(r, s, a_lim, dt)
        assert np.all(np.abs(s_next - s) <= a_lim * dt + 1e-12)
        s = s_next


def test_smoothing_is_eq15_and_reaches_a_held_target():
    a_lim, dt = np.array([0.25, 0.25, 0.5]), 0.002
    s = np.zeros(3)
    target = np.array([0.1, -0.05, 0.2])
    for _ in range(int(0.4 / (0.25 * dt)) + 2):
        expected = np.maximum(np.minimum(target, s + a_lim * dt), s - a_lim * dt)
        s, _ = limit_acceleration(target, s, a_lim, dt)
        np.testing.assert_array_equal(s, expected)
    np.testing.assert_allclose(s, target)


@given(vec3, vec3.filter(lambda n: np.linalg.norm(n) > 1e-3), st.floats(0.001, 0.1))
def test_normal_scaling_keeps_direction_and_bounds_the_induced_normal_speed(v, row, limit):
    scale, z_dot = normal_scale(v, row, limit)
    scaled = v * scale
    assert 0.0 < scale <= 1.0
    assert abs(row @ scaled) <= limit + 1e-12
    assert z_dot == pytest.approx(row @ v)
    if np.linalg.norm(v) > 0:
        # same direction: parallel and not reversed
        assert np.linalg.norm(np.cross(scaled, v)) <= 1e-9 * max(1.0, np.linalg.norm(v)) ** 2
        assert scaled @ v >= 0.0


def test_normal_scaling_acts_only_above_the_limit():
    row = np.array([1.0, 0.0, 0.3])
    assert normal_scale(np.array([0.01, 0.5, 0.0]), row, 0.02) == (1.0, pytest.approx(0.01))
    scale, z_dot = normal_scale(np.array([0.1, 0.0, 0.0]), row, 0.02)
    assert scale == pytest.approx(0.2) and z_dot == pytest.approx(0.1)


def test_saturation_clips_each_dof_and_reports_it():
    out, acted = saturate(np.array([0.5, -0.1, -2.0]), np.array([0.3, 0.3, 0.4]))
    np.testing.assert_allclose(out, [0.3, -0.1, -0.4])
    assert acted
    assert not saturate(np.array([0.1, 0.1, 0.1]), np.array([0.3, 0.3, 0.4]))[1]


def test_shaping_runs_saturation_then_scaling_then_smoothing_and_reports_each():
    params = BaseShapingParams()
    row = np.array([1.0, 0.0, 0.0])  # base x is the tool normal
    shaped = shape_base_command(np.array([1.0, 0.0, 0.0]), np.zeros(3), row, params, 0.002)
    assert shaped.saturated
    assert shaped.induced_normal_speed == pytest.approx(0.3)  # after saturation
    assert shaped.normal_scale == pytest.approx(0.02 / 0.3)
    assert shaped.acceleration_limited
    assert shaped.velocity[0] == pytest.approx(0.25 * 0.002)
    free = shape_base_command(
        np.array([1.0, 0.0, 0.0]), np.zeros(3), row, params, 0.002, near_surface=False
    )
    assert free.normal_scale == 1.0


def test_bad_shaping_parameters_are_refused_with_the_field_name():
    with pytest.raises(ParameterError, match="base.normal_speed_limit"):
        BaseShapingParams(normal_speed_limit=0.0)
    with pytest.raises(ParameterError, match=r"base.acceleration_limit\[1\]"):
        BaseShapingParams(acceleration_limit=(0.25, -1.0, 0.5))

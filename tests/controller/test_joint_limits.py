"""Joint-limit avoidance by weighting (eq. 6) and the arm speed limit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.joint_limits import JointLimitParams, limit_weights, speed_scale

LOWER = np.full(6, -np.pi)
UPPER = np.full(6, np.pi)


def test_weights_stay_one_away_from_the_limits():
    factors, near = limit_weights(np.zeros(6), np.ones(6), LOWER, UPPER, JointLimitParams())
    assert factors is None and not near.any()


def test_weight_grows_as_a_joint_moves_toward_its_limit_and_not_when_it_leaves():
    params = JointLimitParams(margin=0.3, gain=1.0)
    q = np.zeros(6)
    weights = []
    for d in (0.29, 0.2, 0.1, 0.05, 0.01):
        q[2] = np.pi - d
        toward = np.zeros(6)
        toward[2] = 0.1
        factors, near = limit_weights(q, toward, LOWER, UPPER, params)
        assert near[2] and factors[2] == pytest.approx(1.0 + (0.3 / d - 1.0) ** 2)
        weights.append(factors[2])
        away = -toward
        factors_away, _ = limit_weights(q, away, LOWER, UPPER, params)
        assert factors_away[2] == pytest.approx(1.0)
    assert np.all(np.diff(weights) > 0)


@given(st.lists(st.floats(-10.0, 10.0), min_size=6, max_size=6))
def test_speed_scale_brings_every_joint_within_its_limit_keeping_direction(qd):
    qd = np.array(qd)
    limit = np.full(6, np.pi)
    scale = speed_scale(qd, limit)
    assert 0.0 < scale <= 1.0
    assert np.all(np.abs(qd * scale) <= limit + 1e-12)
    if np.abs(qd).max() > np.pi:
        assert np.abs(qd * scale).max() == pytest.approx(np.pi)


@given(
    st.lists(st.floats(-7.0, 7.0), min_size=6, max_size=6),
    st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
)
def test_kept_inner_bounds_give_the_same_weights(q, qd):
    from controller.joint_limits import inner_bounds

    params = JointLimitParams()
    q_arr, qd_arr = np.array(q), np.array(qd)
    kept = inner_bounds(LOWER, UPPER, params)
    a_factors, a_near = limit_weights(q_arr, qd_arr, LOWER, UPPER, params)
    b_factors, b_near = limit_weights(q_arr, qd_arr, LOWER, UPPER, params, kept)
    assert (a_factors is None) == (b_factors is None)
    if a_factors is not None:
        np.testing.assert_array_equal(a_factors, b_factors)
    np.testing.assert_array_equal(a_near, b_near)

"""Whole-body WLN + DLS (eqs. 3-5, 10-12) and adaptive damping (4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.configuration import RobotModel
from controller.redundancy import (
    W_OPERATOR_BASE,
    W_SHARED_BASE,
    DampingParams,
    build_problem,
    damping_squared,
    primary_residual,
    solve,
)

WORK_POSE = np.array([0.3, -0.2, 0.4, -0.4291, -1.6712, 2.2232, -0.552, 1.1417, -1.5708])
STRETCHED = np.array([0.0, 0.0, 0.0, 0.0, -0.3, 0.0, 0.0, 1.5708, 0.0])  # elbow 0: singular


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def test_damping_is_zero_away_from_singularities_and_follows_eq4_near_them():
    p = DampingParams(epsilon=0.04, lambda_max=0.05)
    assert damping_squared(0.04, p) == 0.0
    assert damping_squared(0.5, p) == 0.0
    for sigma in (0.0, 0.01, 0.02, 0.039):
        assert damping_squared(sigma, p) == pytest.approx((1 - sigma / 0.04) ** 2 * 0.05**2)
    assert damping_squared(0.0, p) == pytest.approx(0.05**2)


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_damping_never_increases_with_sigma_and_stays_within_lambda_max(a, b):
    p = DampingParams()
    lo, hi = sorted((a, b))
    assert damping_squared(hi, p) <= damping_squared(lo, p) <= p.lambda_max**2


def test_base_follows_operator_when_primary_task_infeasible_with_w11(robot):
    cfg = robot.configuration(STRETCHED)
    rd = np.array([-0.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # beyond the stretched arm's reach: infeasible
    sd = np.zeros(9)
    sd[:3] = (0.2, -0.1, 0.15)
    problem = build_problem(cfg.J_base, np.array(W_OPERATOR_BASE), rd, sd, DampingParams())
    assert problem.sigma_min < 1e-6 and problem.damped
    qd = solve(problem)
    np.testing.assert_allclose(qd[:3], sd[:3], rtol=1e-6)
    assert np.linalg.norm(primary_residual(problem, qd)) > 0.1  # the task really is not met


def test_base_does_not_follow_operator_when_primary_task_infeasible_with_w12(robot):
    cfg = robot.configuration(STRETCHED)
    rd = np.array([-0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    sd = np.zeros(9)
    sd[:3] = (0.2, -0.1, 0.15)
    qd = solve(build_problem(cfg.J_base, np.array(W_SHARED_BASE), rd, sd, DampingParams()))
    assert np.linalg.norm(qd[:3] - sd[:3]) / np.linalg.norm(sd[:3]) > 0.01


def test_null_space_term_does_not_disturb_the_primary_task_when_undamped(robot):
    cfg = robot.configuration(WORK_POSE)
    rng = np.random.default_rng(0)
    for w in (W_OPERATOR_BASE, W_SHARED_BASE):
        for _ in range(20):
            rd = rng.normal(0.0, 0.05, 6)
            sd = np.concatenate((rng.normal(0.0, 0.2, 3), np.zeros(6)))
            problem = build_problem(cfg.J_base, np.array(w), rd, sd, DampingParams())
            assert problem.lambda_sq == 0.0
            qd = solve(problem)
            np.testing.assert_allclose(cfg.J_base @ qd, rd, atol=1e-9)


def test_solution_equals_the_papers_explicit_formula(robot):
    cfg = robot.configuration(STRETCHED)
    J, w = cfg.J_base, np.array(W_SHARED_BASE)
    rd = np.array([0.02, -0.01, 0.03, 0.1, 0.0, -0.05])
    sd = np.concatenate(([0.1, 0.05, -0.1], np.zeros(6)))
    problem = build_problem(J, w, rd, sd, DampingParams())
    Winv = np.diag(1.0 / w)
    J_sharp = Winv @ J.T @ np.linalg.inv(J @ Winv @ J.T + problem.lambda_sq * np.eye(6))
    expected = J_sharp @ rd + (np.eye(9) - J_sharp @ J) @ sd
    np.testing.assert_allclose(solve(problem), expected, atol=1e-9)


def test_joint_speeds_stay_bounded_through_a_singular_configuration(robot):
    damping = DampingParams(epsilon=0.04, lambda_max=0.05)
    rd = np.array([0.05, 0.05, 0.05, 0.1, 0.1, 0.1])
    worst_damped, worst_plain = 0.0, 0.0
    for elbow in np.linspace(-0.2, 0.2, 401):
        q = STRETCHED.copy()
        q[5] = elbow
        cfg = robot.configuration(q)
        problem = build_problem(cfg.J_base, np.array(W_OPERATOR_BASE), rd, np.zeros(9), damping)
        worst_damped = max(worst_damped, np.abs(solve(problem)).max())
        J_arm = cfg.J_arm_tool
        worst_plain = max(worst_plain, np.abs(np.linalg.pinv(J_arm, rcond=1e-15) @ rd).max())
    # DLS bounds the gain by max(1/ε, 1/(2 λ_max)) = 25; the undamped inverse explodes.
    assert worst_damped <= np.linalg.norm(rd) * 25.0
    assert worst_plain > 10 * worst_damped


def test_blocked_base_solution_matches_the_literal_1e8_formula_where_well_conditioned(robot):
    cfg = robot.configuration(WORK_POSE)
    J, w = cfg.J_base, np.array(W_OPERATOR_BASE)
    rd = np.array([0.02, -0.01, 0.03, 0.1, 0.0, -0.05])
    sd = np.concatenate(([0.1, 0.05, -0.1], np.zeros(6)))
    Winv = np.diag(1.0 / w)
    J_sharp = Winv @ J.T @ np.linalg.inv(J @ Winv @ J.T)
    literal = J_sharp @ rd + (np.eye(9) - J_sharp @ J) @ sd
    np.testing.assert_allclose(
        solve(build_problem(J, w, rd, sd, DampingParams())), literal, atol=1e-7
    )


def test_fast_eigendecomposition_equals_numpys_public_one(robot):
    from controller.redundancy import _eigh

    M = (
        robot.configuration(WORK_POSE).J_tool[:, 3:]
        @ robot.configuration(WORK_POSE).J_tool[:, 3:].T
    )
    values, vectors = _eigh(M)
    ref_values, _ = np.linalg.eigh(M)
    np.testing.assert_allclose(values, ref_values, atol=1e-12)
    np.testing.assert_allclose(vectors @ np.diag(values) @ vectors.T, M, atol=1e-12)

"""Whole-body differential IK: weighted least norm + damped least squares (paper eqs. 3-5, 10-12).

    qd = W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹ rd + α (I − W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹J) sd

The paper writes the null-space term with −α; here it is signed so that the base follows the
operator's command sd (with α = 1 and W from eq. 11 the base rates equal sd). Both terms share one
linear solve: qd = α sd + W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹ (rd − α J sd).

The damping λ² follows the adaptive law (4) from the smallest singular value of the weighted
Jacobian J W^(-1/2), which with the base penalised is the arm's own. One symmetric
eigendecomposition JW⁻¹Jᵀ = V diag(σ²) Vᵀ serves both: it gives σ_min, and the damped inverse
(JW⁻¹Jᵀ + λ²I)⁻¹ = V diag(1/(σ² + λ²)) Vᵀ without a second factorisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.errors import ParameterError
from controller.linalg import eigh as _eigh

# (11): the base only follows the operator; (12): the base helps the primary task when it must.
W_OPERATOR_BASE = (1e8, 1e8, 1e8, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
W_SHARED_BASE = (100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)

# A weight this large is taken at its limit w → ∞: the joint follows sd exactly and leaves the
# primary solve. That is eq. (5) at w = ∞; for w = 1e8 the two differ by O(|rd|/(w λ²)) ≈ 1e-6 at
# a damped singularity, which is what the paper's 1e8 stands for ("blocked" joints).
BLOCKED_WEIGHT = 1e6


@dataclass(frozen=True, slots=True)
class DampingParams:
    """Adaptive damping (4).

    Attributes:
        epsilon: smallest singular value below which damping starts [same unit as J].
        lambda_max: damping at a singular configuration (σ_min = 0).
    """

    epsilon: float = 0.04
    lambda_max: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 < self.epsilon <= 1.0:
            raise ParameterError(f"damping.epsilon = {self.epsilon} must be in (0, 1]")
        if not 0.0 < self.lambda_max <= 1.0:
            raise ParameterError(f"damping.lambda_max = {self.lambda_max} must be in (0, 1]")


def damping_squared(sigma_min: float, params: DampingParams) -> float:
    """Equation (4): λ² = 0 when σ_min ≥ ε, else (1 − σ_min/ε)² λ_max²."""
    if sigma_min >= params.epsilon:
        return 0.0
    return (1.0 - sigma_min / params.epsilon) ** 2 * params.lambda_max**2


class RedundancyProblem(NamedTuple):
    """Equation (5) with everything it needs, built but not solved.

    Attributes:
        J: task Jacobian, shape (m, n).
        w: diagonal of W, shape (n,).
        rd: primary task velocity, shape (m,).
        sd: secondary joint velocity, shape (n,).
        alpha: null-space gain.
        sigma_min: smallest singular value of J W^(-1/2).
        lambda_sq: damping λ² from (4).
        eigvals: σ² of J W^(-1/2), ascending, (m,).
        eigvecs: their eigenvectors V, (m, m).
        free: the joints that take part in the primary solve (w < BLOCKED_WEIGHT): a mask (n,)
            or, in the usual case of the blocked base, the slice 3:.
        unit_free: every free joint weighs 1 (the divisions by w are skipped: x / 1 = x).
    """

    J: np.ndarray
    w: np.ndarray
    rd: np.ndarray
    sd: np.ndarray
    alpha: float
    sigma_min: float
    lambda_sq: float
    eigvals: np.ndarray
    eigvecs: np.ndarray
    free: slice | np.ndarray
    unit_free: bool = False

    @property
    def damped(self) -> bool:
        return self.lambda_sq > 0.0


_BASE_BLOCKED = [False, False, False] + [True] * 6


def free_columns(w: np.ndarray) -> slice | np.ndarray:
    """Columns taking part in the primary solve: a slice in the usual case (base blocked)."""
    mask = w < BLOCKED_WEIGHT
    if mask.tolist() == _BASE_BLOCKED:
        return slice(3, None)
    return mask


def build_problem(
    J: np.ndarray,
    w: np.ndarray,
    rd: np.ndarray,
    sd: np.ndarray,
    damping: DampingParams,
    alpha: float = 1.0,
    free: slice | np.ndarray | None = None,
    unit_free: bool = False,
    gram: tuple[np.ndarray, np.ndarray] | None = None,
) -> RedundancyProblem:
    """Computes σ_min of the weighted Jacobian and the damping; does not solve.

    ``free`` may pass the columns below BLOCKED_WEIGHT when the caller already knows them, and
    ``unit_free`` that each of them weighs 1. ``gram``: the eigendecomposition of
    J_free J_freeᵀ when already computed (``controller.configuration.arm_gram``, for
    ``free = slice(3, None)`` and ``unit_free``).
    """
    if free is None:
        free = free_columns(w)
    if gram is not None and unit_free and isinstance(free, slice):
        eigvals, eigvecs = gram
    else:
        J_free = J[:, free]
        J_w = J_free if unit_free else J_free / w[free]
        eigvals, eigvecs = _eigh(J_w @ J_free.T)  # σ² of J W^(-1/2)
    # Ascending: the smallest is first, and only it may have come out slightly negative.
    smallest = float(eigvals[0])
    if not smallest > 0.0:
        eigvals = np.maximum(eigvals, 0.0)
        smallest = float(eigvals[0])
    sigma_min = math.sqrt(smallest)
    return RedundancyProblem(
        J=J,
        w=w,
        rd=rd,
        sd=sd,
        alpha=alpha,
        sigma_min=sigma_min,
        lambda_sq=damping_squared(sigma_min, damping),
        eigvals=eigvals,
        eigvecs=eigvecs,
        free=free,
        unit_free=unit_free,
    )


def solve(problem: RedundancyProblem) -> np.ndarray:
    """Joint velocities qd, shape (n,), from equation (5)."""
    J, sd, V, free = problem.J, problem.sd, problem.eigvecs, problem.free
    # σ² + λ² > 0 always: σ_min < ε damps with λ² > 0, and σ_min ≥ ε > 0 otherwise.
    lam = problem.lambda_sq
    inv = 1.0 / problem.eigvals if lam == 0.0 else 1.0 / (problem.eigvals + lam)
    alpha = problem.alpha
    if alpha == 1.0:
        residual = problem.rd - J @ sd
        qd = sd.copy()
    else:
        residual = problem.rd - alpha * (J @ sd)
        qd = alpha * sd
    y = V @ (inv * (residual @ V))
    step = y @ J[:, free]
    qd[free] += step if problem.unit_free else step / problem.w[free]
    return qd


def primary_residual(problem: RedundancyProblem, qd: np.ndarray) -> np.ndarray:
    """What the primary task did not get: rd − J qd, shape (m,)."""
    return problem.rd - problem.J @ qd

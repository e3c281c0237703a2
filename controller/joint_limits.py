"""Joint limits: raising a joint's weight as it nears its limit (paper eq. 6) and speed limits."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller.errors import ParameterError


@dataclass(frozen=True, slots=True)
class JointLimitParams:
    """Weight raising near position limits.

    Attributes:
        margin: distance to a limit below which the joint's weight grows [rad].
        gain: w = 1 + gain (margin/d − 1)² inside the margin (d: distance to the limit) [-].
    """

    margin: float = 0.3
    gain: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 < self.margin <= 1.5:
            raise ParameterError(f"joint_limits.margin = {self.margin} rad must be in (0, 1.5]")
        if not 0.0 <= self.gain <= 1e6:
            raise ParameterError(f"joint_limits.gain = {self.gain} must be in [0, 1e6]")


_FALSE = np.zeros(6, dtype=bool)
_FALSE.flags.writeable = False


def limit_weights(
    q: np.ndarray,
    qd_prev: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    params: JointLimitParams,
    inner: Sequence[tuple[float, float]] | None = None,
) -> tuple[np.ndarray | None, np.ndarray]:
    """Weight factors for the arm joints, raised near a limit the joint is moving toward.

    Args:
        q: arm joint angles [rad], shape (6,).
        qd_prev: last commanded arm joint speeds [rad/s], shape (6,); a joint moving away from
            its limit keeps weight 1 so it can leave.
        lower, upper: position limits [rad], shape (6,).
        params: margin and gain.
        inner: ``inner_bounds(lower, upper, params)`` when the caller keeps it (the check of
            the common case then costs no conversion).

    Returns:
        (factors (6,) ≥ 1 to multiply W's arm entries with, or None when no joint is inside its
        margin; near (6,) bool: inside the margin).
    """
    if inner is None:
        inner = inner_bounds(lower, upper, params)
    for x, (lo, hi) in zip(q.tolist(), inner, strict=True):
        if not lo <= x <= hi:
            break
    else:
        return None, _FALSE  # the common case, cheaply
    d_upper = np.maximum(upper - q, 1e-9)
    d_lower = np.maximum(q - lower, 1e-9)
    toward_upper = qd_prev >= 0.0
    d = np.where(toward_upper, d_upper, d_lower)
    near = np.minimum(d_upper, d_lower) < params.margin
    excess = np.maximum(params.margin / d - 1.0, 0.0)
    return 1.0 + params.gain * excess * excess, near


def inner_bounds(
    lower: np.ndarray, upper: np.ndarray, params: JointLimitParams
) -> list[tuple[float, float]]:
    """Per arm joint, the range (lower + margin, upper − margin) in which no weight is raised."""
    m = params.margin
    return [(lo + m, hi - m) for lo, hi in zip(lower.tolist(), upper.tolist(), strict=True)]


def speed_scale(qd_arm: np.ndarray, velocity_limit: np.ndarray) -> float:
    """The factor in (0, 1] bringing every arm joint speed within its limit, keeping direction."""
    peak = max(map(abs, (qd_arm / velocity_limit).tolist()))  # limits > 0: |q / v| = |q| / v
    return 1.0 if peak <= 1.0 else 1.0 / peak

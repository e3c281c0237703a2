"""The tracker's last stage: from the task twist and the shaped base command to joint rates.

The weighted damped least-squares solve (``controller.redundancy``, eqs. 3-5 and 10-12) with the
joint-limit weights (6) and the base command in the null space, then the arm's rates scaled to
their limits, and the arm's manipulability read off the same solve.

With the base blocked (the deadman's stop) the base's weights are eq. (11)'s whatever W says, so
the base moves only as its command does and never on the primary task's behalf (eq. 12).
"""

from __future__ import annotations

import math

import numpy as np

from controller.configuration import Configuration, RobotModel
from controller.flags import Flag
from controller.joint_limits import inner_bounds, limit_weights, speed_scale
from controller.manipulability import manipulability_gradient
from controller.params import ControllerParams
from controller.redundancy import (
    W_OPERATOR_BASE,
    RedundancyProblem,
    build_problem,
    free_columns,
    solve,
)
from controller.robot_io import Feedback

_ZERO6 = np.zeros(6)
_ZERO6.flags.writeable = False
_DAMPED = (Flag.DAMPING_ACTIVE, Flag.NEAR_SINGULARITY)


# What the solve gives: (the solve's joint rates (9,), base first, before the arm's speed limit;
# the arm's commanded rates (6,), within their limits; the factor they were scaled by, 1: none;
# the solve, whose damping and σ_min go to the diagnostics; the manipulability |det J_arm|).
JointRates = tuple[np.ndarray, np.ndarray, float, RedundancyProblem, float]


class JointRateSolver:
    """The solve's constants for one robot and parameter set (weights, the columns they leave
    free, the joint limits' inner bounds)."""

    def __init__(self, params: ControllerParams, robot: RobotModel) -> None:
        self.params = params
        self.robot = robot
        self._w = np.asarray(params.weights, dtype=float)
        self._free = free_columns(self._w)
        self._unit_free = bool(np.all(self._w[self._free] == 1.0))
        self._w_blocked = self._w.copy()
        self._w_blocked[:3] = np.maximum(self._w[:3], W_OPERATOR_BASE[:3])
        self._free_blocked = free_columns(self._w_blocked)
        self._unit_free_blocked = bool(np.all(self._w_blocked[self._free_blocked] == 1.0))
        limits = robot.limits
        self._inner_bounds = inner_bounds(limits.lower, limits.upper, params.joint_limits)

    def solve(
        self,
        feedback: Feedback,
        cfg: Configuration,
        qd_arm_previous: np.ndarray,
        rd: np.ndarray,
        base_cmd: np.ndarray,
        flags: list[Flag],
        base_blocked: bool = False,
    ) -> JointRates:
        """Joint rates for the task twist ``rd`` (6,), tool frame, and the base command (3,),
        appending the flags of the limits that acted; see ``JointRates``. ``base_blocked``: the
        base follows ``base_cmd`` alone (scaled by α), whatever the weights."""
        p, limits = self.params, self.robot.limits
        if base_blocked:
            w, free_0, unit_free = self._w_blocked, self._free_blocked, self._unit_free_blocked
        else:
            w, free_0, unit_free = self._w, self._free, self._unit_free
        factors, _ = limit_weights(
            feedback.q_arm,
            qd_arm_previous,
            limits.lower,
            limits.upper,
            p.joint_limits,
            self._inner_bounds,
        )
        free: slice | np.ndarray | None = free_0
        if factors is not None:
            w = w.copy()
            w[3:] *= factors
            free = None  # a raised weight may block a joint: let the solver look
            flags.append(Flag.JOINT_NEAR_LIMIT)
        J_tool = cfg.J_tool  # (6, 9)
        if p.task_dims == 5:
            gradient = p.manipulability_gain * manipulability_gradient(self.robot, feedback.q())
            sd = np.concatenate((base_cmd, gradient))
            J_task, rd_task = J_tool[:5], rd[:5]
        else:
            sd = np.concatenate((base_cmd, _ZERO6))
            J_task, rd_task = J_tool, rd
        unit = free is free_0 and unit_free
        # The arm's Gram eigendecomposition may have come with the reading's kinematics: the
        # one the solve needs when the base is blocked (free = the arm) at unit weights.
        arm_only = isinstance(free, slice) and unit and J_task is J_tool
        gram = cfg.arm_gram if arm_only else None
        problem = build_problem(
            J_task, w, rd_task, sd, p.damping, p.null_space_gain, free, unit, gram
        )
        qd = solve(problem)
        if problem.damped:
            flags.extend(_DAMPED)
        qd_arm = qd[3:]
        scale = speed_scale(qd_arm, limits.velocity)
        if scale < 1.0:
            flags.append(Flag.ARM_SPEED_LIMITED)
            qd_arm = qd_arm * scale
        manip = _manipulability(problem, J_tool)
        if manip < p.manipulability_warn:
            flags.append(Flag.WORKSPACE_EDGE)
        return qd, qd_arm, scale, problem, manip


def _manipulability(problem: RedundancyProblem, J_tool: np.ndarray) -> float:
    """|det J_arm|: from the solve's eigenvalues when the base is blocked (free = arm), since
    det(J_a W_a⁻¹ J_aᵀ) = det(J_a)² / Π w_a; otherwise directly."""
    if isinstance(problem.free, slice) and problem.J.shape[0] == 6:
        det_sq = math.prod(problem.eigvals.tolist()) * math.prod(problem.w[3:].tolist())
        return math.sqrt(max(det_sq, 0.0))
    return abs(float(np.linalg.det(J_tool[:, 3:])))


__all__ = ["JointRateSolver", "JointRates"]

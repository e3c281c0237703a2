"""The arm's manipulability and its gradient, for the five-dimensional task's null space.

With φ_z left free (task_dims 5) the null space holds one arm motion; pushing it up the
gradient of log |det J_arm| keeps the arm away from singularities and its workspace edge, the
DOF the paper notes its six-dimensional scheme "cannot directly exploit".
"""

from __future__ import annotations

import numpy as np

from controller.configuration import RobotModel

_STEP = 1e-6  # [rad] finite-difference step


def manipulability(robot: RobotModel, q: np.ndarray) -> float:
    """|det J_arm| of the contact-point Jacobian at q (9,)."""
    return abs(float(np.linalg.det(robot.configuration(q).J_arm_tool)))


def manipulability_gradient(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """∂ log|det J_arm| / ∂q_arm, (6,), by forward differences (bounded near singularities)."""
    m0 = max(manipulability(robot, q), 1e-9)
    grad = np.empty(6)
    qp = np.array(q, dtype=float)
    for i in range(6):
        qp[3 + i] += _STEP
        grad[i] = (np.log(max(manipulability(robot, qp), 1e-9)) - np.log(m0)) / _STEP
        qp[3 + i] -= _STEP
    return np.clip(grad, -10.0, 10.0)

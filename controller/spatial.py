"""Small spatial algebra on 3-vectors, written out: numpy's general versions are slow at size 3."""

from __future__ import annotations

import math

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (written out: ``numpy.cross``'s general handling of shapes and axes
    costs far more than the six products at size 3)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix about z by yaw [rad], (3, 3)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two 3-vectors [rad], robust near 0 and π."""
    return math.atan2(float(np.linalg.norm(cross(a, b))), float(a @ b))

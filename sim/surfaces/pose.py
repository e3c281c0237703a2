"""Field validation, the pose (roll-pitch-yaw) and the shared body of ``normal_at``.

Every surface validates its fields here, stores its pose through :func:`_pose` and answers
``normal_at`` through :func:`_normal_query`, which runs its local closest-point solver.
"""

from __future__ import annotations

import math
from typing import Protocol

import mujoco
import numpy as np

from sim.errors import SurfaceError
from transport.wire.surface_schema import rpy_matrix

_EPS = 1e-12


def _fail(owner: str, name: str, value: object, allowed: str) -> SurfaceError:
    return SurfaceError(f"{owner}.{name} = {value!r} is not allowed: {allowed}")


def _positive(owner: str, name: str, value: object, unit: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _fail(owner, name, value, f"must be a finite number > 0 [{unit}]") from None
    if not (math.isfinite(v) and v > 0.0):
        raise _fail(owner, name, value, f"must be a finite number > 0 [{unit}]")
    return v


def _vector(owner: str, name: str, value: object, n: int, unit: str) -> tuple[float, ...]:
    allowed = f"must be {n} finite numbers [{unit}]"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _fail(owner, name, value, allowed) from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise _fail(owner, name, value, allowed)
    return tuple(float(v) for v in arr)


def _quat(rot: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).ravel())
    return q


def _pose(obj: object, owner: str, pos: object, rpy: object) -> None:
    """Validate and store ``pos``/``rpy`` and the derived rotation on a frozen dataclass."""
    p = _vector(owner, "pos", pos, 3, "m")
    a = _vector(owner, "rpy", rpy, 3, "rad")
    object.__setattr__(obj, "pos", p)
    if hasattr(type(obj), "rpy"):
        object.__setattr__(obj, "rpy", a)
    object.__setattr__(obj, "_origin", np.array(p))
    object.__setattr__(obj, "_rot", rpy_matrix(a))


def _to_local(points: np.ndarray, origin: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points (N, 3) to local coordinates (N, 3)."""
    return (points - origin) @ rot


class _LocalSolver(Protocol):
    """What ``_normal_query`` needs of a surface: its pose and a local closest-point solver."""

    @property
    def _origin(self) -> np.ndarray: ...

    @property
    def _rot(self) -> np.ndarray: ...

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def _normal_query(surface: _LocalSolver, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shared body of ``normal_at``: world -> local, the surface's local solver, local -> world."""
    p = np.asarray(points, dtype=float)
    single = p.ndim == 1
    p2 = np.atleast_2d(p)
    if p2.shape[-1] != 3 or p2.ndim != 2:
        raise ValueError(f"normal_at expects a point (3,) or points (N, 3), got shape {p.shape}")
    s, n = surface._closest_local(_to_local(p2, surface._origin, surface._rot))
    s = s @ surface._rot.T + surface._origin
    n = n @ surface._rot.T
    return (s[0], n[0]) if single else (s, n)


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Row-wise unit vectors; rows shorter than 1e-12 become ``fallback``."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    safe = norm > _EPS
    return np.where(safe, v / np.where(safe, norm, 1.0), fallback)

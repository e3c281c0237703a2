"""A solid cylinder with flat caps, and the closest-point solver it shares with :class:`Pipe`."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.surfaces.geoms import _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.pose import _normal_query, _pose, _positive, _unit
from transport.wire.surface_schema import DEFAULTS


def _cylinder_closest(
    p: np.ndarray, radius: float, half: float, axis: int
) -> tuple[np.ndarray, np.ndarray]:
    """Closest boundary point and outward normal of a solid cylinder (axis = local ``axis``)."""
    ax = np.zeros(3)
    ax[axis] = 1.0
    t = p[:, axis]
    radial = p.copy()
    radial[:, axis] = 0.0
    rho = np.linalg.norm(radial, axis=1)
    fallback = np.array([0.0, 0.0, 1.0]) if axis != 2 else np.array([1.0, 0.0, 0.0])
    e = _unit(radial, fallback)
    side = np.where(t >= 0.0, 1.0, -1.0)
    lateral = np.clip(t, -half, half)[:, None] * ax + radius * e
    cap = (side * half)[:, None] * ax + np.minimum(rho, radius)[:, None] * e
    inside = (np.abs(t) <= half) & (rho <= radius)
    use_cap = np.where(inside, half - np.abs(t) < radius - rho, np.abs(t) > half)
    s = np.where(use_cap[:, None], cap, lateral)
    n = np.where(use_cap[:, None], side[:, None] * ax, e)
    edge = (np.abs(t) > half) & (rho > radius)  # outside, beyond the rim: normal towards p
    n = np.where(edge[:, None], _unit(p - s, n), n)
    return s, n


@dataclass(frozen=True, slots=True, kw_only=True)
class Cylinder:
    """A solid cylinder with flat caps, its axis along local z (tilt it with ``rpy``).

    Attributes:
        pos: centre in the world [m].
        radius: [m].
        length: cap-to-cap length [m].
        rpy: orientation [rad]; (0, 0, 0) stands it upright.
    """

    pos: tuple[float, float, float]
    radius: float
    length: float
    rpy: tuple[float, float, float] = DEFAULTS["cylinder"]["rpy"]
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Cylinder", "radius", self.radius, "m"))
        object.__setattr__(self, "length", _positive("Cylinder", "length", self.length, "m"))
        _pose(self, "Cylinder", self.pos, self.rpy)

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the cylinder and its outward normal (radial, cap or rim).

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3).

        Returns:
            closest point(s) [m] and unit normal(s), shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _cylinder_closest(p, self.radius, 0.5 * self.length, axis=2)

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the cylinder to ``spec`` as a static geom named ``name``."""
        geom = _add_geom(
            spec,
            name,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            self._origin,
            self._rot,
            _SURFACE_RGBA,
            (self.radius, 0.5 * self.length, 0.0),
        )
        return SurfaceGeoms((geom,))

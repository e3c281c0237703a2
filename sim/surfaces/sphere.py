"""A sphere (or a dome, if its centre is at or below the floor)."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.surfaces.geoms import _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.pose import _normal_query, _pose, _positive, _unit


@dataclass(frozen=True, slots=True, kw_only=True)
class Sphere:
    """A sphere (a dome if its centre is at or below the floor; that is fine).

    Attributes:
        pos: centre in the world [m].
        radius: [m].
    """

    pos: tuple[float, float, float]
    radius: float
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Sphere", "radius", self.radius, "m"))
        _pose(self, "Sphere", self.pos, (0.0, 0.0, 0.0))

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the sphere and the radial outward normal.

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3); at the centre the normal is +z.

        Returns:
            closest point(s) [m] and unit normal(s), shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = _unit(p, np.array([0.0, 0.0, 1.0]))
        return self.radius * n, n

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the sphere to ``spec`` as a static geom named ``name``."""
        geom = _add_geom(
            spec,
            name,
            mujoco.mjtGeom.mjGEOM_SPHERE,
            self._origin,
            np.eye(3),
            _SURFACE_RGBA,
            (self.radius, 0.0, 0.0),
        )
        return SurfaceGeoms((geom,))

"""A finite rectangular panel whose working face is its local z = 0 face."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.surfaces.geoms import _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.pose import _fail, _normal_query, _pose, _positive, _vector
from transport.wire.surface_schema import DEFAULTS


@dataclass(frozen=True, slots=True, kw_only=True)
class Plane:
    """A finite rectangular panel; its working face is the local z = 0 face, normal local +z.

    Attributes:
        pos: centre of the working face in the world [m].
        size: full side lengths along local x and y [m].
        rpy: orientation [rad]; (0, 0, 0) is a horizontal panel facing up.
        thickness: panel thickness behind the face, along local -z [m].
    """

    pos: tuple[float, float, float]
    size: tuple[float, float] = DEFAULTS["plane"]["size"]
    rpy: tuple[float, float, float] = DEFAULTS["plane"]["rpy"]
    thickness: float = DEFAULTS["plane"]["thickness"]
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        size = _vector("Plane", "size", self.size, 2, "m")
        if min(size) <= 0.0:
            raise _fail("Plane", "size", self.size, "both side lengths must be > 0 [m]")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "thickness", _positive("Plane", "thickness", self.thickness, "m"))
        _pose(self, "Plane", self.pos, self.rpy)

    @property
    def face_normal(self) -> np.ndarray:
        """Working-face unit normal in the world, shape (3,)."""
        return self._rot[:, 2].copy()

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the working face and the face normal.

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3).

        Returns:
            closest point(s) on the face rectangle [m] and unit normal(s), shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        half = 0.5 * np.array(self.size)
        s = np.column_stack([np.clip(p[:, :2], -half, half), np.zeros(len(p))])
        return s, np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape).copy()

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the panel to ``spec`` as a thin static box named ``name``."""
        centre = self._origin + self._rot @ np.array([0.0, 0.0, -0.5 * self.thickness])
        half = (0.5 * self.size[0], 0.5 * self.size[1], 0.5 * self.thickness)
        geom = _add_geom(
            spec, name, mujoco.mjtGeom.mjGEOM_BOX, centre, self._rot, _SURFACE_RGBA, half
        )
        return SurfaceGeoms((geom,))

"""The paper's PVC pipe along its local x axis, optionally resting on two supports."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.surfaces.cylinder import _cylinder_closest
from sim.surfaces.geoms import _FIXTURE_RGBA, _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.pose import _fail, _normal_query, _pose, _positive
from transport.wire.surface_schema import DEFAULTS, rpy_matrix


@dataclass(frozen=True, slots=True, kw_only=True)
class Pipe:
    """The paper's PVC pipe lying along its local x axis, optionally on two supports.

    Attributes:
        pos: centre of the pipe axis in the world [m]; ``pos[2]`` is the axis height (0.9 m in
            the paper).
        radius: outer radius [m] (paper: 0.25, i.e. 0.5 m diameter).
        length: length [m] (paper: 3.0).
        rpy: orientation [rad]; (0, 0, 0) lays the pipe along world x.
        supports: add two blocks from the floor up to the pipe's underside, 15 % of the length in
            from each end (collidable fixtures, not part of the working surface).
    """

    pos: tuple[float, float, float]
    radius: float = DEFAULTS["pipe"]["radius"]
    length: float = DEFAULTS["pipe"]["length"]
    rpy: tuple[float, float, float] = DEFAULTS["pipe"]["rpy"]
    supports: bool = DEFAULTS["pipe"]["supports"]
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("Pipe", "radius", self.radius, "m"))
        object.__setattr__(self, "length", _positive("Pipe", "length", self.length, "m"))
        _pose(self, "Pipe", self.pos, self.rpy)
        if not isinstance(self.supports, bool):
            raise _fail("Pipe", "supports", self.supports, "must be True or False")
        if self.supports:
            axis = self._rot[:, 0]
            if abs(axis[2]) > 0.5:
                raise _fail(
                    "Pipe",
                    "rpy",
                    self.rpy,
                    "must keep the axis within 30 deg of level when supports=True",
                )
            for station in self._support_stations():
                if self._underside(station) <= 0.0:
                    raise _fail(
                        "Pipe",
                        "pos",
                        self.pos,
                        "must put the underside above the floor (z > radius) when supports=True",
                    )

    @property
    def axis_height(self) -> float:
        """Height of the pipe axis centre above the floor [m] (= ``pos[2]``)."""
        return self.pos[2]

    def _support_stations(self) -> tuple[float, float]:
        a = 0.35 * self.length
        return (-a, a)

    def _underside(self, station: float) -> float:
        """World z [m] of the lowest point of the pipe's cross-section at axial ``station``."""
        axis = self._rot[:, 0]
        centre = self._origin + station * axis
        return float(centre[2] - self.radius * math.sqrt(max(0.0, 1.0 - axis[2] ** 2)))

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the pipe and its outward normal (radial on the barrel).

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3).

        Returns:
            closest point(s) [m] and unit normal(s), each shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _cylinder_closest(p, self.radius, 0.5 * self.length, axis=0)

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the pipe (and supports) to ``spec`` as static world geoms named ``name...``."""
        along_x = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z -> x
        working = _add_geom(
            spec,
            name,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            self._origin,
            self._rot @ along_x,
            _SURFACE_RGBA,
            (self.radius, 0.5 * self.length, 0.0),
        )
        fixtures = []
        if self.supports:
            axis = self._rot[:, 0]
            yaw = math.atan2(axis[1], axis[0])
            block = rpy_matrix((0.0, 0.0, yaw))
            for k, station in enumerate(self._support_stations()):
                top = self._underside(station)
                centre = self._origin + station * axis
                size = (0.06, 0.8 * self.radius, 0.5 * top)
                fixtures.append(
                    _add_geom(
                        spec,
                        f"{name}/support{k}",
                        mujoco.mjtGeom.mjGEOM_BOX,
                        np.array([centre[0], centre[1], 0.5 * top]),
                        block,
                        _FIXTURE_RGBA,
                        size,
                    )
                )
        return SurfaceGeoms((working,), tuple(fixtures))

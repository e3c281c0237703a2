"""A wavy panel built as a MuJoCo height field, with an analytic height and gradient."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.surfaces.geoms import SurfaceGeoms
from sim.surfaces.height_field import _add_hfield, _box_clamp, _height_closest
from sim.surfaces.pose import _fail, _normal_query, _pose, _positive, _vector
from transport.wire.surface_schema import DEFAULTS


@dataclass(frozen=True, slots=True, kw_only=True)
class WavyPanel:
    """A wavy panel, z = amplitude * sin(2 pi x / wavelength) * cos(2 pi y / wavelength).

    Built as a MuJoCo height field sampled every ``resolution`` metres; ``normal_at`` uses the
    analytic height and gradient.

    Attributes:
        pos: centre of the mean plane in the world [m].
        size: full side lengths along local x and y [m].
        amplitude: wave amplitude [m] (> 0; a flat panel is a :class:`Plane`).
        wavelength: [m].
        rpy: orientation [rad]; (0, 0, 0) faces up.
        resolution: grid spacing of the height field [m], at most wavelength / 8.
    """

    pos: tuple[float, float, float]
    size: tuple[float, float] = DEFAULTS["wavy_panel"]["size"]
    amplitude: float = DEFAULTS["wavy_panel"]["amplitude"]
    wavelength: float = DEFAULTS["wavy_panel"]["wavelength"]
    rpy: tuple[float, float, float] = DEFAULTS["wavy_panel"]["rpy"]
    resolution: float = DEFAULTS["wavy_panel"]["resolution"]
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        size = _vector("WavyPanel", "size", self.size, 2, "m")
        if min(size) <= 0.0:
            raise _fail("WavyPanel", "size", self.size, "both side lengths must be > 0 [m]")
        object.__setattr__(self, "size", size)
        for name, unit in (("amplitude", "m"), ("wavelength", "m"), ("resolution", "m")):
            object.__setattr__(self, name, _positive("WavyPanel", name, getattr(self, name), unit))
        if self.resolution > self.wavelength / 8.0:
            raise _fail(
                "WavyPanel",
                "resolution",
                self.resolution,
                f"must be <= wavelength / 8 = {self.wavelength / 8.0:g} m to sample the wave",
            )
        if self.resolution > 0.5 * min(size):
            raise _fail(
                "WavyPanel", "resolution", self.resolution, "must be <= half the shorter side [m]"
            )
        _pose(self, "WavyPanel", self.pos, self.rpy)

    def height(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height and gradient at local points.

        Args:
            xy: local (x, y) [m], shape (N, 2).

        Returns:
            h [m], dh/dx, dh/dy, each shape (N,).
        """
        k = 2.0 * np.pi / self.wavelength
        sx, cx = np.sin(k * xy[:, 0]), np.cos(k * xy[:, 0])
        sy, cy = np.sin(k * xy[:, 1]), np.cos(k * xy[:, 1])
        a = self.amplitude
        return a * sx * cy, a * k * cx * cy, -a * k * sx * sy

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the wave and its upward normal (from the analytic gradient).

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3); clamped to the panel's extent.

        Returns:
            closest point(s) [m] and unit normal(s), shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _height_closest(p, self.height, _box_clamp(0.5 * self.size[0], 0.5 * self.size[1]))

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the panel to ``spec`` as a height field named ``name``."""
        hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]
        nx = int(math.ceil(self.size[0] / self.resolution)) + 1
        ny = int(math.ceil(self.size[1] / self.resolution)) + 1
        gx, gy = np.meshgrid(np.linspace(-hx, hx, nx), np.linspace(-hy, hy, ny))
        h, _, _ = self.height(np.column_stack([gx.ravel(), gy.ravel()]))
        geom = _add_hfield(
            spec, name, h.reshape(ny, nx), hx, hy, np.zeros(2), self._origin, self._rot
        )
        return SurfaceGeoms((geom,))

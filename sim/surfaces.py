"""Surfaces the tool presses on: their description, their MuJoCo geometry and their true normals.

Every surface is a frozen dataclass with keyword-only fields, validated when it is made (a bad
field raises :class:`~sim.errors.SurfaceError` naming the field, its value and what is allowed).

Pose convention (every surface): ``pos`` (3,) [m] is the origin of the surface's local frame in
the world, ``rpy`` (3,) [rad] its roll, pitch, yaw about the fixed world axes X, then Y, then Z,
so ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` maps local to world coordinates.

Local frames:

* :class:`Pipe`: origin at the centre of the pipe axis, axis along local x. ``pos[2]`` is the axis
  height (the paper's pipe: 0.9 m); there is no separate axis-height field.
* :class:`Plane`: origin at the centre of the working face, working face normal = local +z (the
  panel's thickness lies behind it, along local -z).
* :class:`Sphere`: origin at the centre.
* :class:`Cylinder`: origin at the centre, axis along local z (MuJoCo's convention).
* :class:`WavyPanel`: origin at the centre of the mean plane, wave height along local +z.
* :class:`MeshSurface`: the mesh file's own coordinates (times ``scale``).

MuJoCo collides a mesh geom through its convex hull, so :class:`MeshSurface` checks convexity and
refuses a concave mesh unless asked to rasterise it into a height field.

``normal_at`` returns the closest surface point and the true outward unit normal, for one point
(3,) or many (N, 3); it is pure numpy and cheap enough to call at 500 Hz.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, NamedTuple, Protocol

import mujoco
import numpy as np

from sim.errors import SurfaceError

_EPS = 1e-12
_SURFACE_RGBA = (0.55, 0.62, 0.70, 1.0)
_FIXTURE_RGBA = (0.45, 0.35, 0.25, 1.0)


class SurfaceGeoms(NamedTuple):
    """Names of the geoms a surface added to a spec.

    Attributes:
        working: geoms of the surface itself (what ``normal_at`` describes).
        fixtures: other collidable geoms that belong to it (e.g. a pipe's supports).
    """

    working: tuple[str, ...]
    fixtures: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# validation and pose helpers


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


def _rotation(rpy: tuple[float, ...]) -> np.ndarray:
    """Rotation matrix (3, 3) of fixed-axis roll-pitch-yaw: Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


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
    object.__setattr__(obj, "_rot", _rotation(a))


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


_HeightFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
_ClampFn = Callable[[np.ndarray], np.ndarray]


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


def _add_geom(
    spec: mujoco.MjSpec,
    name: str,
    gtype: mujoco.mjtGeom,
    pos: np.ndarray,
    rot: np.ndarray,
    rgba: tuple[float, ...],
    size: tuple[float, ...] | np.ndarray = (0.0, 0.0, 0.0),
) -> str:
    """A static, collidable world geom whose contact parameters yield to the pad's."""
    geom = spec.worldbody.add_geom()
    geom.name = name
    geom.type = gtype
    geom.size = np.asarray(size, dtype=float)
    geom.pos = np.asarray(pos, dtype=float)
    geom.quat = _quat(rot)
    geom.rgba = np.asarray(rgba, dtype=float)
    geom.contype = 1
    geom.conaffinity = 1
    # Lower priority than the pad (0): the pad's friction, solref and solimp govern the contact.
    geom.priority = -1
    return name


# --------------------------------------------------------------------------------------------
# shared closest-point solvers (local coordinates, rows of points)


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


def _height_closest(
    p: np.ndarray, height: _HeightFn, clamp: _ClampFn
) -> tuple[np.ndarray, np.ndarray]:
    """Closest point and upward normal of a height surface z = h(x, y).

    A few tangent-plane projections from the vertical projection: exact on a plane, and within
    ~curvature x distance^2 otherwise (plenty for a pad within a few cm of the surface).
    """
    q = clamp(p[:, :2])
    for _ in range(3):
        h, gx, gy = height(q)
        n = np.stack([-gx, -gy, np.ones_like(h)], axis=1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        s = np.column_stack([q, h])
        proj = p - np.sum((p - s) * n, axis=1, keepdims=True) * n
        q = clamp(proj[:, :2])
    h, gx, gy = height(q)
    n = np.stack([-gx, -gy, np.ones_like(h)], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.column_stack([q, h]), n


def _box_clamp(half_x: float, half_y: float, cx: float = 0.0, cy: float = 0.0) -> _ClampFn:
    lo = np.array([cx - half_x, cy - half_y])
    hi = np.array([cx + half_x, cy + half_y])
    return lambda xy: np.clip(xy, lo, hi)


def _add_hfield(
    spec: mujoco.MjSpec,
    name: str,
    heights: np.ndarray,
    half_x: float,
    half_y: float,
    centre_local: np.ndarray,
    origin: np.ndarray,
    rot: np.ndarray,
) -> str:
    """Add a height field asset and its geom.

    Args:
        heights: absolute local heights [m], shape (ny, nx); row 0 at the lowest y, column 0 at
            the lowest x (MuJoCo's layout).
        half_x, half_y: half extents of the grid [m].
        centre_local: local (x, y) of the grid centre [m], shape (2,).
    """
    lo, hi = float(heights.min()), float(heights.max())
    span = max(hi - lo, 1e-6)
    base = max(0.02, 0.1 * span)
    hfield = spec.add_hfield()
    hfield.name = f"{name}/hfield"
    hfield.nrow, hfield.ncol = heights.shape
    hfield.size = np.array([half_x, half_y, span, base])
    hfield.userdata = ((heights - lo) / span).astype(np.float32).ravel().tolist()
    geom_local = np.array([centre_local[0], centre_local[1], lo])
    _add_geom(
        spec, name, mujoco.mjtGeom.mjGEOM_HFIELD, origin + rot @ geom_local, rot, _SURFACE_RGBA
    )
    spec.geom(name).hfieldname = hfield.name
    return name


# --------------------------------------------------------------------------------------------
# primitives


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
    radius: float = 0.25
    length: float = 3.0
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    supports: bool = True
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
            block = _rotation((0.0, 0.0, yaw))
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
    size: tuple[float, float] = (1.0, 1.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thickness: float = 0.02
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
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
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


# --------------------------------------------------------------------------------------------
# height fields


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
    size: tuple[float, float] = (1.0, 1.0)
    amplitude: float = 0.02
    wavelength: float = 0.3
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    resolution: float = 0.01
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


@dataclass(frozen=True, slots=True)
class _Raster:
    """A regular grid of heights with bilinear interpolation (local coordinates).

    Attributes:
        lo: (x, y) of grid node (0, 0) [m], shape (2,).
        step: (dx, dy) node spacing [m], shape (2,).
        heights: [m], shape (ny, nx); row = y index.
    """

    lo: np.ndarray
    step: np.ndarray
    heights: np.ndarray

    @property
    def half(self) -> np.ndarray:
        ny, nx = self.heights.shape
        return 0.5 * self.step * np.array([nx - 1, ny - 1])

    def height(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ny, nx = self.heights.shape
        u = np.clip((xy - self.lo) / self.step, 0.0, [nx - 1, ny - 1])
        i = np.minimum(np.floor(u[:, 0]).astype(int), nx - 2)
        j = np.minimum(np.floor(u[:, 1]).astype(int), ny - 2)
        fu, fv = u[:, 0] - i, u[:, 1] - j
        H = self.heights
        h00, h10, h01, h11 = H[j, i], H[j, i + 1], H[j + 1, i], H[j + 1, i + 1]
        h = (1 - fu) * (1 - fv) * h00 + fu * (1 - fv) * h10 + (1 - fu) * fv * h01 + fu * fv * h11
        gx = ((1 - fv) * (h10 - h00) + fv * (h11 - h01)) / self.step[0]
        gy = ((1 - fu) * (h01 - h00) + fu * (h11 - h10)) / self.step[1]
        return h, gx, gy


def _rasterise_top(vertices: np.ndarray, faces: np.ndarray, resolution: float) -> _Raster:
    """The mesh's top surface seen along local +z, sampled on a grid over its xy bounding box.

    Grid nodes that no triangle covers take the mesh's lowest z (the floor of its bounding box).
    """
    lo_xy, hi_xy = vertices[:, :2].min(axis=0), vertices[:, :2].max(axis=0)
    extent = hi_xy - lo_xy
    counts = np.maximum(np.ceil(extent / resolution).astype(int) + 1, 2)
    step = extent / (counts - 1)
    xs = lo_xy[0] + step[0] * np.arange(counts[0])
    ys = lo_xy[1] + step[1] * np.arange(counts[1])
    top = np.full((counts[1], counts[0]), -np.inf)
    tol = 1e-9
    for a, b, c in vertices[faces]:
        det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        if abs(det) < 1e-14:  # seen edge-on from above: a wall, covered by its neighbours
            continue
        tri_lo = np.minimum(np.minimum(a, b), c)[:2]
        tri_hi = np.maximum(np.maximum(a, b), c)[:2]
        i0, i1 = np.searchsorted(xs, tri_lo[0] - tol), np.searchsorted(xs, tri_hi[0] + tol)
        j0, j1 = np.searchsorted(ys, tri_lo[1] - tol), np.searchsorted(ys, tri_hi[1] + tol)
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1])
        w1 = ((gx - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (gy - a[1])) / det
        w2 = ((b[0] - a[0]) * (gy - a[1]) - (gx - a[0]) * (b[1] - a[1])) / det
        w0 = 1.0 - w1 - w2
        inside = (w0 >= -1e-7) & (w1 >= -1e-7) & (w2 >= -1e-7)
        z = np.where(inside, w0 * a[2] + w1 * b[2] + w2 * c[2], -np.inf)
        np.maximum(top[j0:j1, i0:i1], z, out=top[j0:j1, i0:i1])
    top[~np.isfinite(top)] = vertices[:, 2].min()
    return _Raster(lo=lo_xy, step=step, heights=top)


# --------------------------------------------------------------------------------------------
# meshes


def _read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of an ASCII or binary STL as (corners (3F, 3), faces (F, 3)), unwelded."""
    raw = path.read_bytes()
    head = raw[:1024].lower()
    ascii_like = head.lstrip().startswith(b"solid") and b"facet" in head and b"vertex" in head
    if not ascii_like and len(raw) >= 84:
        (count,) = struct.unpack_from("<I", raw, 80)
        if count > 0 and len(raw) == 84 + 50 * count:
            records = np.frombuffer(
                raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                count=count, offset=84,
            )  # fmt: skip
            corners = records["v"].astype(float).reshape(-1, 3)
            return corners, np.arange(len(corners)).reshape(-1, 3)
    if not ascii_like:
        raise SurfaceError(f"MeshSurface.path = '{path}' is neither an ASCII nor a binary STL")
    rows: list[list[float]] = []
    for line in raw.decode("ascii", errors="replace").splitlines():
        words = line.split()
        if words and words[0].lower() == "vertex":
            try:
                rows.append([float(w) for w in words[1:4]])
            except ValueError:
                raise SurfaceError(
                    f"MeshSurface.path = '{path}': bad STL line {line.strip()!r}"
                ) from None
    if not rows or len(rows) % 3:
        raise SurfaceError(
            f"MeshSurface.path = '{path}': {len(rows)} STL vertices, need 3 per facet (>= 1)"
        )
    return np.array(rows, dtype=float), np.arange(len(rows)).reshape(-1, 3)


def _weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than 1e-7 x the mesh size; drop faces that lose a corner."""
    used = np.unique(faces)
    diag = float(np.linalg.norm(np.ptp(vertices[used], axis=0)))
    quantum = 1e-7 * max(diag, _EPS)
    _, first, inverse = np.unique(
        np.round(vertices / quantum).astype(np.int64), axis=0, return_index=True,
        return_inverse=True,
    )  # fmt: skip
    faces = inverse.reshape(-1)[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(len(first), -1)
    remap[used] = np.arange(len(used))
    return vertices[first[used]], remap[faces]


def _open_edges(faces: np.ndarray) -> int:
    """Number of edges not shared by exactly two faces (0 for a closed, manifold mesh)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangulated faces (fans of polygons) of a Wavefront OBJ."""
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        words = line.split()
        if not words:
            continue
        try:
            if words[0] == "v":
                vertices.append([float(w) for w in words[1:4]])
            elif words[0] == "f":
                idx = [int(w.split("/")[0]) for w in words[1:]]
                idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]
                faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
        except ValueError:
            raise SurfaceError(
                f"MeshSurface.path = '{path}': bad OBJ line {number}: {line.strip()!r}"
            ) from None
    if not vertices or not faces:
        raise SurfaceError(f"MeshSurface.path = '{path}': OBJ has no vertices or no faces")
    f = np.array(faces, dtype=int)
    if f.min() < 0 or f.max() >= len(vertices):
        raise SurfaceError(f"MeshSurface.path = '{path}': OBJ face index out of range")
    return np.array(vertices, dtype=float), f


def _concavity(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> float:
    """Depth [m] of the deepest concavity: 0 for a convex mesh.

    For each face plane, the vertices must all lie on one side; the depth is, over the faces, the
    largest distance reached on the lesser side. A closed mesh whose every face plane supports the
    vertex set is its own convex hull.
    """
    depth = 0.0
    origin = vertices[faces[:, 0]]
    chunk = max(1, 1_000_000 // max(len(vertices), 1))
    for k in range(0, len(faces), chunk):
        d = np.einsum("fvk,fk->fv", vertices[None, :, :] - origin[k : k + chunk, None, :],
                      normals[k : k + chunk])  # fmt: skip
        lesser = np.minimum(d.max(axis=1), -d.min(axis=1))
        depth = max(depth, float(lesser.max()))
    return depth


def _closest_on_triangles(
    p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of each triangle to each point.

    Args:
        p: points, shape (N, 3); a, b, c: triangle corners, each shape (F, 3).

    Returns:
        closest points (N, F, 3) and squared distances (N, F).
    """
    P = p[:, None, :]
    ab, ac = b - a, c - a
    nrm = np.cross(ab, ac)
    nn = np.einsum("fk,fk->f", nrm, nrm)
    # projection onto the plane and its barycentric coordinates
    ap = P - a
    t = np.einsum("nfk,fk->nf", ap, nrm) / nn
    q = P - t[..., None] * nrm
    aq = q - a
    w_b = np.einsum("nfk,fk->nf", np.cross(aq, ac), nrm) / nn
    w_c = np.einsum("nfk,fk->nf", np.cross(ab, aq), nrm) / nn
    inside = (w_b >= 0.0) & (w_c >= 0.0) & (w_b + w_c <= 1.0)
    best = q
    best_d = np.where(inside, np.einsum("nfk,nfk->nf", P - q, P - q), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        e = v - u
        s = np.clip(np.einsum("nfk,fk->nf", P - u, e) / np.einsum("fk,fk->f", e, e), 0.0, 1.0)
        x = u + s[..., None] * e
        dx = np.einsum("nfk,nfk->nf", P - x, P - x)
        better = dx < best_d
        best = np.where(better[..., None], x, best)
        best_d = np.where(better, dx, best_d)
    return best, best_d


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshSurface:
    """A surface loaded from an STL (ASCII or binary) or OBJ file.

    A convex mesh becomes a MuJoCo mesh geom. A concave one cannot (MuJoCo would collide its
    convex hull): ``concave="refuse"`` raises :class:`~sim.errors.SurfaceError`, and
    ``concave="heightfield"`` rasterises the top surface seen along the mesh's local +z into a
    height field (overhangs are filled in; grid nodes outside the footprint sit at the mesh's
    lowest z).

    Attributes:
        path: the mesh file (.stl or .obj), relative to the working directory or absolute.
        pos: where the mesh's own origin goes in the world [m].
        scale: uniform factor from file units to metres.
        rpy: orientation of the mesh's own frame [rad].
        concave: what to do with a concave mesh, "refuse" or "heightfield".
        resolution: grid spacing of the height field when one is built [m].
    """

    path: Path
    pos: tuple[float, float, float]
    scale: float = 1.0
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    concave: Literal["refuse", "heightfield"] = "refuse"
    resolution: float = 0.005
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)
    _vertices: np.ndarray = field(init=False, repr=False, compare=False)
    _faces: np.ndarray = field(init=False, repr=False, compare=False)
    _normals: np.ndarray = field(init=False, repr=False, compare=False)
    _raster: _Raster | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "MeshSurface"
        object.__setattr__(self, "scale", _positive(owner, "scale", self.scale, "m per unit"))
        object.__setattr__(self, "resolution", _positive(owner, "resolution", self.resolution, "m"))
        if self.concave not in ("refuse", "heightfield"):
            raise _fail(owner, "concave", self.concave, 'must be "refuse" or "heightfield"')
        _pose(self, owner, self.pos, self.rpy)
        path = Path(self.path)
        object.__setattr__(self, "path", path)
        suffix = path.suffix.lower()
        if suffix not in (".stl", ".obj"):
            raise _fail(owner, "path", str(path), "must name a .stl or .obj file")
        if not path.is_file():
            raise _fail(owner, "path", str(path), "must name an existing file")
        vertices, faces = _read_stl(path) if suffix == ".stl" else _read_obj(path)
        vertices, faces = _weld(vertices * self.scale, faces)
        normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                           vertices[faces[:, 2]] - vertices[faces[:, 0]])  # fmt: skip
        area2 = np.linalg.norm(normals, axis=1)
        diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
        keep = area2 > 1e-12 * max(diag, _EPS) ** 2
        faces, normals = faces[keep], normals[keep] / area2[keep, None]
        spread = np.linalg.svd(vertices - vertices.mean(axis=0), compute_uv=False)
        if len(faces) < 4 or spread[-1] <= 1e-9 * max(spread[0], _EPS):
            raise _fail(
                owner, "path", str(path), "the mesh encloses no volume (flat?); use a Plane"
            )
        # orient every face normal away from the vertex centroid (inside any convex mesh)
        outward = np.einsum("fk,fk->f", vertices[faces[:, 0]] - vertices.mean(axis=0), normals)
        normals = np.where(outward[:, None] < 0.0, -normals, normals)
        depth = _concavity(vertices, normals, faces)
        open_edges = _open_edges(faces)
        raster = None
        if depth > 1e-5 * diag or open_edges:
            if self.concave == "refuse":
                why = (
                    f"a concavity {1e3 * depth:.3g} mm deep"
                    if depth > 1e-5 * diag
                    else f"an open surface: {open_edges} edges not shared by two faces"
                )
                raise SurfaceError(
                    f"MeshSurface(path='{path}'): the mesh is not convex ({why}) and MuJoCo "
                    "would collide its convex hull, not this surface. Pass "
                    'concave="heightfield" to rasterise its top surface (seen along the '
                    "mesh's local +z) into a height field, or split it into closed convex "
                    "parts, one MeshSurface each."
                )
            raster = _rasterise_top(vertices, faces, self.resolution)
        object.__setattr__(self, "_vertices", vertices)
        object.__setattr__(self, "_faces", faces)
        object.__setattr__(self, "_normals", normals)
        object.__setattr__(self, "_raster", raster)

    @property
    def is_convex(self) -> bool:
        """Whether the mesh is convex (then it is collided exactly as a mesh geom)."""
        return self._raster is None

    @property
    def vertices_world(self) -> np.ndarray:
        """Mesh vertices placed in the world [m], shape (V, 3)."""
        return self._vertices @ self._rot.T + self._origin

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point and outward normal: of the nearest face (convex), or of the height field.

        Args:
            point_world: query point(s) [m], shape (3,) or (N, 3).

        Returns:
            closest point(s) [m] and unit normal(s), shaped like the input.
        """
        return _normal_query(self, point_world)

    def _closest_local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._raster is not None:
            r = self._raster
            half = r.half
            centre = r.lo + half
            return _height_closest(p, r.height, _box_clamp(half[0], half[1], *centre))
        v, f = self._vertices, self._faces
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        out_s, out_n = np.empty_like(p), np.empty_like(p)
        chunk = max(1, 1_000_000 // len(f))
        for k in range(0, len(p), chunk):
            s, d2 = _closest_on_triangles(p[k : k + chunk], a, b, c)
            nearest = np.argmin(d2, axis=1)
            rows = np.arange(len(nearest))
            out_s[k : k + chunk] = s[rows, nearest]
            out_n[k : k + chunk] = self._normals[nearest]
        return out_s, out_n

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the mesh (convex) or its height field (concave) to ``spec`` as geom ``name``."""
        if self._raster is not None:
            r = self._raster
            half = r.half
            geom = _add_hfield(
                spec, name, r.heights, half[0], half[1], r.lo + half, self._origin, self._rot
            )
            return SurfaceGeoms((geom,))
        mesh = spec.add_mesh()
        mesh.name = f"{name}/mesh"
        mesh.uservert = self._vertices.ravel().tolist()
        mesh.userface = self._faces.ravel().tolist()
        geom = _add_geom(
            spec, name, mujoco.mjtGeom.mjGEOM_MESH, self._origin, self._rot, _SURFACE_RGBA
        )
        spec.geom(name).meshname = mesh.name
        return SurfaceGeoms((geom,))


Surface = Pipe | Plane | Sphere | Cylinder | WavyPanel | MeshSurface
"""Any surface the world builder accepts."""

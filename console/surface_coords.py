"""Coordinates on the scenario's surfaces: a world point to (u, v) on a surface and back.

Each surface kind (``console.surfaces.Shape``) has its own 2-D chart, in metres along the
surface, so a trace or a coverage grid drawn in it keeps distances:

- ``pipe`` (axis local x): u = axial position, v = arc length ``r·atan2(z, y)`` (0 on local +y,
  growing toward local +z);
- ``cylinder`` (axis local z): u = axial position, v = arc length ``r·atan2(-y, -x)`` (0 on
  local -x);
- ``plane`` and ``wavy_panel``: u, v = local x, y (the wavy panel's height is ignored: its slope
  stays small);
- ``sphere``: longitude ``atan2(-y, -x)`` (0 on local -x), latitude ``asin(z / |p|)``;
  u = ``r·longitude·cos(latitude)`` (the arc along the parallel), v = ``r·latitude`` (the
  sinusoidal projection: equal-area, true to distances along every parallel and along the
  central meridian; away from it, a distance north-south is stretched as the meridians slant).

The seams of the cylinder and the sphere (longitude ±π) are on local +x, away from the robot: a
scenario puts these surfaces ahead of the robot (world +x, unrotated), so the side worked on
faces local -x, and the chart is continuous there.

``locate`` picks the surface nearest a point (within ``max_distance``), which is how the console
knows which surface the tool is working on.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from console.surfaces import Shape, wavy_height

MAX_DISTANCE = 0.08  # [m] a point farther from every surface is on none

AXIS_LABELS: dict[str, tuple[str, str]] = {
    "pipe": ("axial [m]", "arc length [m]"),
    "cylinder": ("axial [m]", "arc length [m]"),
    "plane": ("x [m]", "y [m]"),
    "wavy_panel": ("x [m]", "y [m]"),
    "sphere": ("longitude arc [m]", "latitude arc [m]"),
}


class Located(NamedTuple):
    """A point on one surface: the shape, its chart coordinates (u, v) [m] and the point's
    distance to the surface [m]."""

    shape: Shape
    u: float
    v: float
    distance: float


def to_local(shape: Shape, p_world: np.ndarray) -> np.ndarray:
    """World points (N, 3) or (3,) in the shape's local frame [m]."""
    return (np.asarray(p_world, dtype=float) - shape.position) @ shape.rotation


def chart(shape: Shape, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, distance to the surface) of world points (N, 3) [m], each (N,)."""
    local = np.atleast_2d(to_local(shape, p_world))
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    k, prm = shape.kind, shape.params
    if k == "pipe":
        r, half = prm["radius"], prm["length"] / 2
        u, v = x, r * np.arctan2(z, y)
        dist = np.hypot(np.hypot(y, z) - r, np.maximum(np.abs(x) - half, 0.0))
    elif k == "cylinder":
        r, half = prm["radius"], prm["length"] / 2
        u, v = z, r * np.arctan2(-y, -x)
        dist = np.hypot(np.hypot(x, y) - r, np.maximum(np.abs(z) - half, 0.0))
    elif k == "sphere":
        r = prm["radius"]
        norm = np.maximum(np.linalg.norm(local, axis=1), 1e-12)
        lat = np.arcsin(np.clip(z / norm, -1.0, 1.0))
        u, v = r * np.arctan2(-y, -x) * np.cos(lat), r * lat
        dist = np.abs(norm - r)
    else:  # plane, wavy_panel
        sx, sy = (s / 2 for s in prm["size"])
        h = wavy_height(x, y, prm["amplitude"], prm["wavelength"]) if k == "wavy_panel" else 0.0
        u, v = x, y
        outside = np.hypot(np.maximum(np.abs(x) - sx, 0.0), np.maximum(np.abs(y) - sy, 0.0))
        dist = np.hypot(z - h, outside)
    return u, v, dist


def point(shape: Shape, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World points (N, 3) on the surface at chart coordinates (u, v) [m] (the inverse of
    ``chart``)."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    k, prm = shape.kind, shape.params
    if k == "pipe":
        r = prm["radius"]
        a = v / r
        local = np.stack([u, r * np.cos(a), r * np.sin(a)], axis=-1)
    elif k == "cylinder":
        r = prm["radius"]
        a = v / r
        local = np.stack([-r * np.cos(a), -r * np.sin(a), u], axis=-1)
    elif k == "sphere":
        r = prm["radius"]
        local = r * _sphere_direction(u, v, r)
    else:
        h = (
            wavy_height(u, v, prm["amplitude"], prm["wavelength"])
            if k == "wavy_panel"
            else np.zeros_like(u)
        )
        local = np.stack([u, v, h], axis=-1)
    return local @ shape.rotation.T + shape.position


def locate(
    shapes: list[Shape], p_world: np.ndarray, max_distance: float = MAX_DISTANCE
) -> Located | None:
    """The surface nearest the world point ``p_world`` (3,), or None beyond ``max_distance``."""
    best: Located | None = None
    for shape in shapes:
        u, v, d = chart(shape, p_world)
        if d[0] <= max_distance and (best is None or d[0] < best.distance):
            best = Located(shape, float(u[0]), float(v[0]), float(d[0]))
    return best


def normal(shape: Shape, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Outward unit normals (N, 3) in the world at chart coordinates (u, v) (the wavy panel's:
    its mean plane's)."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    k, prm = shape.kind, shape.params
    zero, one = np.zeros_like(u), np.ones_like(u)
    if k == "pipe":
        a = v / prm["radius"]
        local = np.stack([zero, np.cos(a), np.sin(a)], axis=-1)
    elif k == "cylinder":
        a = v / prm["radius"]
        local = np.stack([-np.cos(a), -np.sin(a), zero], axis=-1)
    elif k == "sphere":
        local = _sphere_direction(u, v, prm["radius"])
    else:
        local = np.stack([zero, zero, one], axis=-1)
    return local @ shape.rotation.T


def _sphere_direction(u: np.ndarray, v: np.ndarray, r: float) -> np.ndarray:
    """The unit direction (N, 3) in the sphere's frame of chart coordinates (u, v) [m]."""
    lat = v / r
    cos_lat = np.cos(lat)
    lon = u / (r * np.maximum(cos_lat, 1e-12))  # at a pole every longitude is the same point
    return np.stack([-cos_lat * np.cos(lon), -cos_lat * np.sin(lon), np.sin(lat)], axis=-1)

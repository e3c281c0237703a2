"""Height surfaces z = h(x, y): closest points, MuJoCo height fields and mesh rasters.

Shared by :class:`~sim.surfaces.WavyPanel` and a concave :class:`~sim.surfaces.MeshSurface`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.surfaces.geoms import _SURFACE_RGBA, _add_geom

_HeightFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
_ClampFn = Callable[[np.ndarray], np.ndarray]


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

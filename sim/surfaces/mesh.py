"""A surface loaded from an STL or OBJ file.

A convex mesh becomes a MuJoCo mesh geom; a concave one is refused or rasterised into a height
field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from sim.errors import SurfaceError
from sim.surfaces.convexity import _concavity, _open_edges
from sim.surfaces.geoms import _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.height_field import (
    _add_hfield,
    _box_clamp,
    _height_closest,
    _Raster,
    _rasterise_top,
)
from sim.surfaces.mesh_io import _read_obj, _read_stl, _weld
from sim.surfaces.pose import _EPS, _fail, _normal_query, _pose, _positive
from transport.wire.surface_schema import DEFAULTS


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
    scale: float = DEFAULTS["mesh"]["scale"]
    rpy: tuple[float, float, float] = DEFAULTS["mesh"]["rpy"]
    concave: Literal["refuse", "heightfield"] = DEFAULTS["mesh"]["concave"]
    resolution: float = DEFAULTS["mesh"]["resolution"]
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

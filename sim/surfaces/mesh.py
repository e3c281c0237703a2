"""A surface loaded from a mesh file (STL, OBJ, PLY, GLB / glTF).

A convex mesh becomes one MuJoCo mesh geom. A concave or open one is touched by the pad itself
(``concave="exact"``, the default: ``sim.pad_contact``), or becomes convex pieces, each a mesh
geom (``"decompose"``), or a height field (``"heightfield"``), or is refused (``"refuse"``).
The true surface (``normal_at``, for the metrics) is the mesh itself with smooth normals, never
a piece's hull or a facet.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from sim.errors import SurfaceError
from sim.surfaces import convexity
from sim.surfaces.contact_planes import add_proxies
from sim.surfaces.decomposition import Pieces, decompose, thicken
from sim.surfaces.decomposition_cache import cache_key, cached_pieces
from sim.surfaces.geoms import _SURFACE_RGBA, SurfaceGeoms, _add_geom
from sim.surfaces.height_field import (
    _add_hfield,
    _box_clamp,
    _height_closest,
    _Raster,
    _rasterise_top,
)
from sim.surfaces.mesh_io import FORMATS, parse_mesh, read_mesh_bytes, scaled, weld
from sim.surfaces.pose import _EPS, _fail, _normal_query, _pose, _positive
from sim.surfaces.smooth_normals import corner_normals, settle_creases, vertex_faces
from sim.surfaces.triangle_search import TriangleIndex
from transport.wire.surface_schema import DEFAULTS

CONCAVE = ("decompose", "exact", "heightfield", "refuse")


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshSurface:
    """A surface loaded from a mesh file.

    A convex closed mesh becomes one MuJoCo mesh geom. Otherwise (a concavity, or an open
    sheet), by ``concave``:

    * ``"decompose"``: convex pieces within ``tolerance`` of the surface (CoACD), each a mesh
      geom of the world body, cached beside the file (``sim.surfaces.decomposition_cache``).
      A sheet is first thickened by ``thickness`` behind the side its winding faces.
    * ``"exact"``: the pad touches the mesh itself: ``sim.pad_contact`` places contact planes
      where a sphere of the pad's radius meets the triangles (``sim.surfaces.sphere_contact``),
      before every physics step. The mesh is drawn, never collided as a hull. Only the pad
      collides with it (the only collidable geom of the robot).
    * ``"heightfield"``: the top surface seen along the mesh's local +z, rasterised every
      ``resolution`` into a height field (overhangs filled in; grid nodes outside the footprint
      at the mesh's lowest z). ``normal_at`` then answers for that height field.
    * ``"refuse"``: :class:`~sim.errors.SurfaceError`.

    Attributes:
        path: the mesh file (.stl, .obj, .ply, .glb, .gltf), relative to the working directory
            or absolute.
        pos: where the mesh's own origin goes in the world [m].
        scale: uniform factor from file units to metres.
        rpy: orientation of the mesh's own frame [rad].
        concave: what to do with a concave or open mesh (:data:`CONCAVE`).
        resolution: grid spacing of the height field when one is built [m].
        tolerance: how far the convex pieces may stand off the surface [m].
        thickness: how far behind its faces an open sheet is made solid [m].
    """

    path: Path
    pos: tuple[float, float, float]
    scale: float = DEFAULTS["mesh"]["scale"]
    rpy: tuple[float, float, float] = DEFAULTS["mesh"]["rpy"]
    concave: Literal["decompose", "exact", "heightfield", "refuse"] = DEFAULTS["mesh"]["concave"]
    resolution: float = DEFAULTS["mesh"]["resolution"]
    tolerance: float = DEFAULTS["mesh"]["tolerance"]
    thickness: float = DEFAULTS["mesh"]["thickness"]
    _origin: np.ndarray = field(init=False, repr=False, compare=False)
    _rot: np.ndarray = field(init=False, repr=False, compare=False)
    _vertices: np.ndarray = field(init=False, repr=False, compare=False)
    _faces: np.ndarray = field(init=False, repr=False, compare=False)
    _corner_normals: np.ndarray = field(init=False, repr=False, compare=False)
    _around: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)
    _index: TriangleIndex | None = field(init=False, repr=False, compare=False)
    _raster: _Raster | None = field(init=False, repr=False, compare=False)
    _pieces: Pieces | None = field(init=False, repr=False, compare=False)
    _is_concave: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "MeshSurface"
        for name, unit in (
            ("scale", "m per unit"),
            ("resolution", "m"),
            ("tolerance", "m"),
            ("thickness", "m"),
        ):
            object.__setattr__(self, name, _positive(owner, name, getattr(self, name), unit))
        if self.concave not in CONCAVE:
            raise _fail(owner, "concave", self.concave, f"must be one of {list(CONCAVE)}")
        _pose(self, owner, self.pos, self.rpy)
        path = Path(self.path)
        object.__setattr__(self, "path", path)
        suffix = path.suffix.lower()
        if suffix not in FORMATS:
            raise _fail(
                owner, "path", str(path), f"must name a file ending in one of {list(FORMATS)}"
            )
        if not path.is_file():
            raise _fail(owner, "path", str(path), "must name an existing file")
        raw = read_mesh_bytes(path)
        vertices, faces = parse_mesh(raw, suffix, path)
        vertices, faces = weld(scaled(vertices, faces, self.scale, path), faces)
        flat = _fail(owner, "path", str(path), "the mesh encloses no volume (flat?); use a Plane")
        if len(faces) < 4:  # welded, fewer faces with three distinct corners than a tetrahedron
            raise flat
        tri = vertices[faces]
        area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
        faces = faces[area2 > 1e-12 * max(diag, _EPS) ** 2]
        spread = np.linalg.svd(vertices - vertices.mean(axis=0), compute_uv=False)
        if len(faces) < 4 or spread[-1] <= 1e-9 * max(spread[0], _EPS):
            raise flat
        faces, why = _orient(vertices, faces, diag)
        pieces: Pieces | None = None
        raster = None
        index = None
        if why is not None:
            if self.concave == "refuse":
                raise SurfaceError(
                    f"MeshSurface(path='{path}'): the mesh is not convex ({why}) and MuJoCo "
                    "would collide its convex hull, not this surface. Pass "
                    'concave="exact" (the default) for the pad to touch the mesh itself, '
                    'concave="decompose" to collide it as convex pieces, concave="heightfield" '
                    "to rasterise its top surface (seen along the mesh's local +z) into a "
                    "height field, or split it into closed convex parts, one MeshSurface each."
                )
            if self.concave == "heightfield":
                raster = _rasterise_top(vertices, faces, self.resolution)
            elif self.concave == "exact":
                if not convexity.consistently_wound(faces):
                    raise SurfaceError(
                        f"MeshSurface(path='{path}'): neighbouring faces are wound opposite "
                        "ways, so the mesh has no outside for the pad to touch; export it with "
                        'consistent normals (or pass concave="heightfield")'
                    )
            else:
                pieces = self._pieces_of(raw, vertices, faces)
        if raster is None:
            index = TriangleIndex.build(vertices, faces)
            object.__setattr__(self, "_corner_normals", corner_normals(vertices, faces))
            object.__setattr__(self, "_around", vertex_faces(faces, len(vertices)))
        object.__setattr__(self, "_vertices", vertices)
        object.__setattr__(self, "_faces", faces)
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_raster", raster)
        object.__setattr__(self, "_pieces", pieces)
        object.__setattr__(self, "_is_concave", why is not None)

    def _pieces_of(self, raw: bytes, vertices: np.ndarray, faces: np.ndarray) -> Pieces:
        closed = convexity.open_edges(faces) == 0
        if not convexity.consistently_wound(faces):
            raise SurfaceError(
                f"MeshSurface(path='{self.path}'): neighbouring faces are wound opposite ways, "
                "so the mesh has no outside to decompose; export it with consistent normals "
                '(or pass concave="heightfield")'
            )
        parameters: dict[str, float | str] = {"scale": self.scale, "tolerance": self.tolerance}
        solid = (vertices, faces)
        if not closed:
            parameters["thickness"] = self.thickness
            solid = thicken(vertices, faces, self.thickness)

        def build() -> Pieces:
            return [p for p in decompose(*solid, self.tolerance) if _solid_piece(p)]

        pieces = cached_pieces(self.path, cache_key(raw, parameters), build)
        if not pieces:
            raise SurfaceError(f"MeshSurface(path='{self.path}'): the decomposition is empty")
        return pieces

    @property
    def is_convex(self) -> bool:
        """Whether the mesh is convex (then it is collided exactly as one mesh geom)."""
        return self._raster is None and self._pieces is None and not self.exact_contact

    @property
    def exact_contact(self) -> bool:
        """Whether the pad touches this (concave or open) mesh itself (``concave="exact"``)."""
        return (
            self.concave == "exact"
            and self._raster is None
            and self._pieces is None
            and (self._is_concave)
        )

    @property
    def local_vertices(self) -> np.ndarray:
        """Vertices in the mesh's own frame (times ``scale``) [m], (V, 3)."""
        return self._vertices

    @property
    def local_faces(self) -> np.ndarray:
        """Triangles, wound outward where that can be told, (F, 3)."""
        return self._faces

    @property
    def local_corner_normals(self) -> np.ndarray:
        """The smooth normal at each face corner, mesh frame, (F, 3, 3)."""
        return self._corner_normals

    @property
    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The mesh frame in the world: origin [m] (3,) and rotation (3, 3), local to world."""
        return self._origin, self._rot

    @property
    def collision_pieces(self) -> int:
        """Number of convex mesh geoms it is collided as (0: a height field or the exact
        contact)."""
        if self._raster is not None or self.exact_contact:
            return 0
        return 1 if self._pieces is None else len(self._pieces)

    @property
    def vertices_world(self) -> np.ndarray:
        """Mesh vertices placed in the world [m], shape (V, 3)."""
        return self._vertices @ self._rot.T + self._origin

    def normal_at(self, point_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest point on the mesh and the smooth outward normal there (the corner normals of
        its triangle, interpolated); or of the height field (``concave="heightfield"``).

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
        assert self._index is not None
        index = self._index
        points, face, w = index.closest(p)
        n = np.einsum("nk,nkj->nj", w, self._corner_normals[face])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        n = settle_creases(
            p, points, face, w, n, self._faces, index.corners, self._corner_normals, self._around
        )
        return points, n

    def add_to(self, spec: mujoco.MjSpec, name: str) -> SurfaceGeoms:
        """Add the mesh (convex), its convex pieces or its height field to ``spec``: geom
        ``name``, or ``name/0``, ``name/1``, ... for the pieces."""
        if self._raster is not None:
            r = self._raster
            half = r.half
            geom = _add_hfield(
                spec, name, r.heights, half[0], half[1], r.lo + half, self._origin, self._rot
            )
            return SurfaceGeoms((geom,))
        if self.exact_contact:
            drawn = self._add_mesh(spec, f"{name}/drawn", self._vertices, self._faces)
            spec.geom(drawn).contype = spec.geom(drawn).conaffinity = 0
            return SurfaceGeoms(add_proxies(spec, name))
        if self._pieces is None:
            return SurfaceGeoms((self._add_mesh(spec, name, self._vertices, self._faces),))
        return SurfaceGeoms(
            tuple(
                self._add_mesh(spec, f"{name}/{k}", v, f) for k, (v, f) in enumerate(self._pieces)
            )
        )

    def _add_mesh(self, spec: mujoco.MjSpec, name: str, v: np.ndarray, f: np.ndarray) -> str:
        mesh = spec.add_mesh()
        mesh.name = f"{name}/mesh"
        mesh.uservert = v.ravel().tolist()
        mesh.userface = f.ravel().tolist()
        geom = _add_geom(
            spec, name, mujoco.mjtGeom.mjGEOM_MESH, self._origin, self._rot, _SURFACE_RGBA
        )
        spec.geom(name).meshname = mesh.name
        return geom


def _orient(vertices: np.ndarray, faces: np.ndarray, diag: float) -> tuple[np.ndarray, str | None]:
    """Faces wound outward where that can be told, and why the mesh is not convex (None: it
    is). A closed mesh wound consistently turns outward by its volume's sign, one wound any way
    from its centroid (right if it is convex); an open one keeps its winding."""
    tolerance = 1e-5 * diag
    open_edges = convexity.open_edges(faces)
    if open_edges:
        return faces, f"an open surface: {open_edges} edges not shared by two faces"
    if convexity.consistently_wound(faces):
        if convexity.signed_volume(vertices, faces) < 0.0:
            faces = faces[:, [0, 2, 1]]
        depth = convexity.concavity(vertices, faces)
    else:
        rewound = convexity.orient_from_centroid(vertices, faces)
        if not convexity.consistently_wound(rewound):
            return faces, "faces wound opposite ways around a concavity"
        faces, depth = rewound, convexity.concavity(vertices, rewound)
    return faces, (None if depth <= tolerance else f"a concavity {1e3 * depth:.3g} mm deep")


def _solid_piece(piece: tuple[np.ndarray, np.ndarray]) -> bool:
    """Whether a piece has a volume MuJoCo can take the hull of (CoACD may leave slivers)."""
    v, f = piece
    if len(v) < 4 or len(f) < 4:
        return False
    spread = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
    return bool(spread[-1] > 1e-6 * max(spread[0], _EPS))

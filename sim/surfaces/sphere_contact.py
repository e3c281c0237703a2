"""Where a sphere touches a triangle mesh, for the pad's exact contact with a concave mesh.

MuJoCo collides a mesh geom through its convex hull. Cut into convex pieces (CoACD), a concave
surface is collided through the pieces' hulls, whose faces bridge each piece's concavity: on the
hard suite's bowl the pad's contact normal stood 3.6° RMS (13° at worst) off the surface's, on
the dented panel 2.4° (9.5°), and the tool aligned to those lids, not to the surface. A sphere,
though, touches a surface where the surface comes closest to its centre, so the pad's contacts
can be computed on the mesh itself: this module finds them, and ``sim.pad_contact`` places a
plane there, tangent to the surface, for MuJoCo to collide the pad with (its own sphere-plane
contact: depth, friction cone, solver parameters all unchanged).

Contacts per smooth region: the mesh is split along its sharp edges (faces meeting at more than
:data:`~sim.surfaces.smooth_normals.CREASE`, and open borders) into regions. In each region
near the sphere the closest point is one contact: on a smooth region (the bowl: one region) a
sphere whose radius is below the surface's radii of curvature touches at one point; a step's
inner corner (tread and riser) gives two. The contact normal is the smooth normal there (corner
normals interpolated, as the ground truth reads it), except on a sharp edge, where it points
from the edge to the centre: a sphere rolling over a step's edge. Two regions whose closest
points coincide (a sphere on the edge they share) make one contact.

Queries are local: the faces within ``reach`` of the sphere are gathered once and reused while
the centre stays within half of it, so a step costs a few vectorised operations on a few hundred
faces whatever the mesh's size.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.surfaces.smooth_normals import CREASE

MERGE_DISTANCE = 1e-6  # [m]: two regions' closest points nearer than this are one contact
MERGE_COS = math.cos(math.radians(2.0))  # ... if their normals also agree within this


class Contact(NamedTuple):
    """A point where the sphere's surface meets the mesh (or would, for ``dist`` > radius):
    the closest point [m], the contact normal (unit, toward the centre) and the centre's
    distance from the point [m]."""

    point: np.ndarray
    normal: np.ndarray
    dist: float


def _regions(
    faces: np.ndarray, crease: np.ndarray, pairs: list[tuple[int, int, int]]
) -> np.ndarray:
    """Connected components of the faces across their non-crease edges, shape (F,)."""
    n = len(faces)
    parent = np.arange(n)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = int(parent[i])
        return i

    for f, k, g in pairs:
        if not crease[f, k]:
            a, b = find(f), find(g)
            if a != b:
                parent[max(a, b)] = min(a, b)
    roots = np.array([find(i) for i in range(n)])
    _, label = np.unique(roots, return_inverse=True)
    return label.astype(np.int64)


def _edge_pairs(faces: np.ndarray) -> list[tuple[int, int, int]]:
    """(face, edge k of it, the face across) for every interior edge shared by two faces."""
    a = faces
    b = np.roll(faces, -1, axis=1)  # edge k runs from corner k to corner k + 1
    lo, hi = np.minimum(a, b).ravel(), np.maximum(a, b).ravel()
    key = lo.astype(np.int64) * (int(faces.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    same = np.flatnonzero(sk[1:] == sk[:-1])
    out = []
    for s in same:
        i, j = int(order[s]), int(order[s + 1])
        out.append((i // 3, i % 3, j // 3))
        out.append((j // 3, j % 3, i // 3))
    return out


def crease_edges(
    vertices: np.ndarray, faces: np.ndarray, pairs: list[tuple[int, int, int]] | None = None
) -> np.ndarray:
    """Whether each face's edge k (corner k to k + 1) is sharp: an open border, shared by more
    than two faces, or between faces turning by more than CREASE; shape (F, 3)."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    crease = np.ones((len(faces), 3), dtype=bool)
    shared = np.zeros((len(faces), 3), dtype=np.int64)
    cos_crease = math.cos(CREASE)
    for f, k, g in _edge_pairs(faces) if pairs is None else pairs:
        shared[f, k] += 1
        if float(n[f] @ n[g]) >= cos_crease:
            crease[f, k] = False
    crease |= shared > 1
    return crease


class SphereContacts:
    """The contacts of a sphere of ``radius`` with a mesh (in the mesh's own frame).

    Args:
        vertices: (V, 3) [m]; faces: (F, 3), wound counter-clockwise seen from outside.
        corner_normal: the smooth normal of each face corner, (F, 3, 3).
        radius: the sphere's radius [m].
        reach: how far beyond ``radius`` faces are gathered for the local queries [m].
    """

    def __init__(
        self,
        vertices: np.ndarray,
        faces: np.ndarray,
        corner_normal: np.ndarray,
        radius: float,
        reach: float = 0.012,
    ) -> None:
        tri = vertices[faces]  # (F, 3, 3)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        n = np.cross(b - a, c - a)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self.radius = float(radius)
        self.reach = float(reach)
        self._tri = tri
        self._n = n
        self._n_off = np.einsum("fk,fk->f", n, a)
        # In-plane inward normals of the three edges: inside the face iff all three >= 0.
        starts = tri
        ends = np.roll(tri, -1, axis=1)
        d = ends - starts  # (F, 3, 3): edge k from corner k to k + 1
        inward = np.cross(n[:, None, :], d)
        self._inward = inward
        self._inward_off = np.einsum("fkj,fkj->fk", inward, starts)
        self._edge_dir = d
        self._edge_len2 = np.maximum(np.einsum("fkj,fkj->fk", d, d), 1e-300)
        self._corner_normal = corner_normal
        pairs = _edge_pairs(faces)
        self._crease = crease_edges(vertices, faces, pairs)
        self._region = _regions(faces, self._crease, pairs)
        on_crease = np.zeros(len(vertices), dtype=bool)
        for k in range(3):
            sharp = self._crease[:, k]
            on_crease[faces[sharp, k]] = True
            on_crease[faces[sharp, (k + 1) % 3]] = True
        self._corner_on_crease = on_crease[faces]  # (F, 3)
        self._centroid = tri.mean(axis=1)
        self._centroid_sq = np.einsum("fk,fk->f", self._centroid, self._centroid)
        self._bound = np.linalg.norm(tri - self._centroid[:, None, :], axis=2).max(axis=1)
        self._cache_centre: np.ndarray | None = None
        self._near = np.zeros(0, dtype=np.int64)

    @property
    def regions(self) -> int:
        """Number of smooth regions the mesh splits into along its sharp edges."""
        return int(self._region.max()) + 1 if len(self._region) else 0

    def _gather(self, centre: np.ndarray) -> None:
        limit = self.radius + self.reach
        c = centre
        d2 = self._centroid_sq - 2.0 * (self._centroid @ c) + float(c @ c)
        near = np.flatnonzero(d2 <= (limit + self._bound) ** 2)
        near = near[np.argsort(self._region[near], kind="stable")]
        self._near = near
        self._cache_centre = centre.copy()
        # The near faces' data, contiguous: a query is then a few matrix-vector products.
        self._q_n = self._n[near]
        self._q_n_off = self._n_off[near]
        self._q_inward = self._inward[near].reshape(-1, 3)
        self._q_inward_off = self._inward_off[near].ravel()
        start = self._tri[near].reshape(-1, 3)
        direction = self._edge_dir[near].reshape(-1, 3)
        self._q_start = start
        self._q_dir = direction
        self._q_len2 = self._edge_len2[near].ravel()
        self._q_start_dir = np.einsum("ij,ij->i", start, direction)
        self._q_start_sq = np.einsum("ij,ij->i", start, start)
        region = self._region[near]
        first = np.flatnonzero(np.r_[True, region[1:] != region[:-1]])
        self._q_spans = list(zip(first.tolist(), np.r_[first[1:], len(near)].tolist(), strict=True))

    def contacts(self, centre: np.ndarray, within: float) -> list[Contact]:
        """The contacts of the sphere centred at ``centre`` [m] (mesh frame) whose centre is
        within ``within`` [m] of the mesh (``within`` <= radius + reach / 2), nearest first."""
        c = np.asarray(centre, dtype=float)
        cc = self._cache_centre
        if cc is None or float(np.linalg.norm(c - cc)) > 0.5 * self.reach:
            self._gather(c)
        n_near = len(self._near)
        if n_near == 0:
            return []
        # Closest point within each face (where the centre projects inside it, in front).
        s = self._q_n @ c - self._q_n_off
        side = (self._q_inward @ c - self._q_inward_off).reshape(n_near, 3)
        face_d = np.where((side.min(axis=1) >= 0.0) & (s >= 0.0), s, np.inf)
        # Closest point on each edge (its ends included), from |c - a|^2, (c - a).d and |d|^2.
        cd = self._q_dir @ c - self._q_start_dir
        t = np.clip(cd / self._q_len2, 0.0, 1.0)
        rel_sq = self._q_start_sq - 2.0 * (self._q_start @ c) + float(c @ c)
        edge_d2 = np.maximum(rel_sq - 2.0 * t * cd + t * t * self._q_len2, 0.0)
        edge_d = np.sqrt(edge_d2).reshape(n_near, 3)
        best = np.minimum(face_d, edge_d.min(axis=1))  # (N,)
        out: list[Contact] = []
        for lo, hi in self._q_spans:
            i = lo + int(np.argmin(best[lo:hi]))
            dist = float(best[i])
            if dist > within:
                continue
            contact = self._contact(c, int(self._near[i]), i, dist, face_d, edge_d, t)
            if not any(
                float(np.linalg.norm(contact.point - o.point)) < MERGE_DISTANCE
                and float(contact.normal @ o.normal) > MERGE_COS
                for o in out
            ):
                out.append(contact)
        out.sort(key=lambda k: k.dist)
        return out

    def _contact(
        self,
        c: np.ndarray,
        f: int,
        i: int,
        dist: float,
        face_d: np.ndarray,
        edge_d: np.ndarray,
        t: np.ndarray,
    ) -> Contact:
        tri, corner = self._tri[f], self._corner_normal[f]
        if face_d[i] <= edge_d[i].min():  # inside the face: the smooth normal there
            point = c - dist * self._n[f]
            w = _barycentric(point, tri)
            normal = w @ corner
            return Contact(point, normal / max(float(np.linalg.norm(normal)), 1e-300), dist)
        k = int(np.argmin(edge_d[i]))
        tk = float(t[3 * i + k])
        point = tri[k] + tk * (tri[(k + 1) % 3] - tri[k])
        corner_k = k if tk <= 1e-12 else (k + 1) % 3 if tk >= 1.0 - 1e-12 else -1
        if self._crease[f, k] or (corner_k >= 0 and self._corner_on_crease[f, corner_k]):
            # On a sharp edge or a corner on one: from the edge to the centre.
            direction = c - point
            if dist > 1e-12:
                return Contact(point, direction / dist, dist)
            return Contact(point, self._n[f].copy(), dist)
        normal = (1.0 - tk) * corner[k] + tk * corner[(k + 1) % 3]
        return Contact(point, normal / max(float(np.linalg.norm(normal)), 1e-300), dist)


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Weights of ``p`` (in the triangle's plane) on the corners of ``tri`` (3, 3)."""
    v0, v1, v2 = tri[1] - tri[0], tri[2] - tri[0], p - tri[0]
    d00, d01, d11 = float(v0 @ v0), float(v0 @ v1), float(v1 @ v1)
    d20, d21 = float(v2 @ v0), float(v2 @ v1)
    den = d00 * d11 - d01 * d01
    if den <= 1e-300:
        return np.full(3, 1.0 / 3.0)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.array([1.0 - v - w, v, w])

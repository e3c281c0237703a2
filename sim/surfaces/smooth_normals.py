"""The smooth normal of a triangle mesh at a point on it, for the true surface of the metrics.

The normal at a point of a triangle interpolates the triangle's corner normals with the
barycentric weights. A corner's normal averages, weighted by their angle at the vertex, the
normals of the faces around it that turn by less than :data:`CREASE` from its own face, so a
tessellated curve reads smooth and a sharp edge (a step, a box) stays sharp.

On a sharp edge itself the closest point belongs to the faces on both sides, and which one the
search (``sim.surfaces.triangle_search``) returns is a tie. :func:`settle_creases` breaks it as
a sphere resting on the edge would: the face whose normal is nearest the direction from the
edge to the query point (a dome pad's centre on a step's edge reads the tread it stands on
until it has rolled more than half way round the edge).
"""

from __future__ import annotations

import math

import numpy as np

from sim.surfaces.triangle_search import _CHUNK, _closest_pairwise

CREASE = math.radians(30.0)  # faces turning more than this from a corner's face keep their edge


def corner_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each face corner's smooth normal (see the module's docstring).

    Args:
        vertices: (V, 3); faces: (F, 3), wound counter-clockwise seen from outside.

    Returns:
        unit normals, shape (F, 3, 3): corner k of face f.
    """
    tri = vertices[faces]  # (F, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    angle = np.empty((len(faces), 3))
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.einsum("fk,fk->f", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300
        )
        angle[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    # Corners grouped by vertex; within a group, every pair (corner, neighbour corner).
    corner_vertex = faces.ravel()
    order = np.argsort(corner_vertex, kind="stable")
    group_start = np.searchsorted(corner_vertex[order], corner_vertex[order], side="left")
    degree = np.bincount(corner_vertex, minlength=len(vertices))[corner_vertex[order]]
    out = np.empty((len(faces) * 3, 3))
    cos_crease = math.cos(CREASE)
    face_of = order // 3  # face of each sorted corner
    step = max(1, _CHUNK // max(int(degree.max()), 1))
    for lo in range(0, len(order), step):
        hi = min(lo + step, len(order))
        d = degree[lo:hi]
        mine = np.repeat(np.arange(lo, hi), d)
        offset = np.arange(len(mine)) - np.repeat(np.cumsum(d) - d, d)
        other = np.repeat(group_start[lo:hi], d) + offset
        f_mine, f_other = face_of[mine], face_of[other]
        weight = angle.ravel()[order[other]] * (
            np.einsum("pk,pk->p", n[f_mine], n[f_other]) >= cos_crease
        )
        summed = np.zeros((hi - lo, 3))
        for k in range(3):
            summed[:, k] = np.bincount(mine - lo, weights=weight * n[f_other, k], minlength=hi - lo)
        out[order[lo:hi]] = summed
    corner = out.reshape(-1, 3, 3)
    norm = np.linalg.norm(corner, axis=2, keepdims=True)
    return np.where(norm > 1e-12, corner / np.maximum(norm, 1e-300), n[:, None, :])


def vertex_faces(faces: np.ndarray, vertex_count: int) -> tuple[np.ndarray, np.ndarray]:
    """The faces around each vertex, as (start, faces): vertex v's are
    ``faces[start[v]:start[v + 1]]``; shapes (V + 1,) and (3 F,)."""
    order = np.argsort(faces.ravel(), kind="stable")
    counts = np.bincount(faces.ravel(), minlength=vertex_count)
    start = np.concatenate(([0], np.cumsum(counts)))
    return start, order // 3


def settle_creases(
    p: np.ndarray,
    closest: np.ndarray,
    face: np.ndarray,
    weights: np.ndarray,
    normals: np.ndarray,
    faces: np.ndarray,
    corners: np.ndarray,
    corner_normal: np.ndarray,
    around: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """The normals of ``TriangleIndex.closest``'s answers (``sim.surfaces.triangle_search``),
    with ties on sharp edges broken (see the module's docstring); ``normals`` (N, 3) is updated
    in place and returned.

    Only answers on an edge or a corner of their face whose smooth normal turns more than
    half of :data:`CREASE` from the direction to the query point are looked at again: on a
    smooth or a flat part of the mesh nothing changes.
    """
    direction = p - closest
    dist = np.linalg.norm(direction, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = direction / dist[:, None]
        off = np.einsum("nk,nk->n", normals, direction) < math.cos(CREASE / 2)
    todo = np.flatnonzero(off & (weights.min(axis=1) < 1e-9) & (dist > 1e-12))
    start, incident = around
    for i in todo:
        verts = faces[face[i]][weights[i] > 1e-9]
        cands = np.unique(np.concatenate([incident[start[v] : start[v + 1]] for v in verts]))
        m = len(cands)
        tri = corners[cands]
        d2, w = _closest_pairwise(np.repeat(p[i : i + 1], m, 0), tri[:, 0], tri[:, 1], tri[:, 2])
        near = d2 <= dist[i] ** 2 * (1.0 + 1e-6) + 1e-18
        n = np.einsum("mk,mkj->mj", w[near], corner_normal[cands[near]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        best = int(np.argmax(n @ direction[i]))
        normals[i] = n[best]
    return normals

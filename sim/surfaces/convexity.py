"""A mesh's topology and shape: open edges, consistent winding, orientation and convexity.

Every test works on edges (sorting, no all-pairs), so a 50 000-triangle mesh is classified in a
fraction of a second.
"""

from __future__ import annotations

import math

import numpy as np


def _edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directed edges (3F, 2) in face order (edge k of face f: corner k -> corner k + 1) and the
    undirected edge id of each, shape (3F,)."""
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    n = int(directed.max(initial=0)) + 1
    key = np.minimum(directed[:, 0], directed[:, 1]) * n + np.maximum(
        directed[:, 0], directed[:, 1]
    )
    _, edge_id = np.unique(key, return_inverse=True)
    return directed, edge_id.reshape(-1)


def open_edges(faces: np.ndarray) -> int:
    """Number of edges not shared by exactly two faces (0 for a closed, manifold mesh)."""
    _, edge_id = _edges(faces)
    counts = np.bincount(edge_id)
    return int(np.count_nonzero(counts != 2))


def consistently_wound(faces: np.ndarray) -> bool:
    """Whether no directed edge appears twice: neighbouring faces are wound the same way."""
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    key = directed[:, 0] * (int(directed.max(initial=0)) + 1) + directed[:, 1]
    return len(np.unique(key)) == len(key)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed [m³], positive when the faces are wound counter-clockwise seen from
    outside (meaningful for a closed, consistently wound mesh)."""
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    return float(np.einsum("fk,fk->f", a, np.cross(b, c)).sum() / 6.0)


def orient_from_centroid(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces rewound so each normal points away from the vertex centroid (outward for a convex
    mesh, whatever its file's winding)."""
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    outward = np.einsum("fk,fk->f", a - vertices.mean(axis=0), np.cross(b - a, c - a))
    return np.where(outward[:, None] < 0.0, faces[:, [0, 2, 1]], faces)


def concavity(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Depth [m] of the deepest concavity of a closed mesh wound outward: 0 when convex.

    Across each edge, the far corner of one face must lie on or behind the other face's plane
    (the edge is convex); the depth is the largest distance in front. A closed surface convex at
    every edge bounds a convex body when it wraps once: its vertices' angle defects add up to
    4 pi; anything else (two bodies in one file, a torus) counts as a concavity the size of the
    mesh.
    """
    directed, edge_id = _edges(faces)
    order = np.argsort(edge_id, kind="stable")
    pairs = order.reshape(-1, 2)  # the two half-edges of each edge (the mesh is closed)
    face_of, corner_of = pairs // 3, pairs % 3
    a = vertices[faces[:, 0]]
    n = np.cross(vertices[faces[:, 1]] - a, vertices[faces[:, 2]] - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    # the corner of face 1 opposite the shared edge: corner (k + 2) mod 3 of half-edge k
    far = vertices[faces[face_of[:, 1], (corner_of[:, 1] + 2) % 3]]
    depth = np.einsum("ek,ek->e", far - a[face_of[:, 0]], n[face_of[:, 0]])
    deepest = max(float(depth.max(initial=0.0)), 0.0)
    tri = vertices[faces]
    angles = np.zeros(len(vertices))
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.einsum("fk,fk->f", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300
        )
        np.add.at(angles, faces[:, k], np.arccos(np.clip(cos, -1.0, 1.0)))
    used = np.bincount(faces.ravel(), minlength=len(vertices)) > 0
    total_defect = float(np.sum(2.0 * math.pi - angles[used]))
    if abs(total_defect - 4.0 * math.pi) > 1e-3:
        return max(deepest, float(np.linalg.norm(np.ptp(vertices, axis=0))))
    return deepest


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Angle-weighted mean of the face normals at each vertex (unit, (V, 3)): the direction a
    sheet is thickened along."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    out = np.zeros_like(vertices)
    for k in range(3):
        e1 = tri[:, (k + 1) % 3] - tri[:, k]
        e2 = tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.einsum("fk,fk->f", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300
        )
        w = np.arccos(np.clip(cos, -1.0, 1.0))
        for j in range(3):
            out[:, j] += np.bincount(faces[:, k], weights=w * n[:, j], minlength=len(vertices))
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)

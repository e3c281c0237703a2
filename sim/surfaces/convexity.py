"""Whether a mesh is convex and closed: its deepest concavity and its open edges."""

from __future__ import annotations

import numpy as np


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


def _open_edges(faces: np.ndarray) -> int:
    """Number of edges not shared by exactly two faces (0 for a closed, manifold mesh)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts != 2))

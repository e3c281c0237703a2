"""Convex pieces of a concave mesh (CoACD), and the solid a surface sheet stands for.

MuJoCo collides every mesh geom through its convex hull, so a concave surface becomes several
convex mesh geoms of the same body (MuJoCo's documentation, "Convex decomposition", names CoACD
for it). CoACD cuts the solid with planes until every piece is within ``tolerance`` of its
convex hull (its "real metric" mode: the tolerance is in metres), so the pad meets the hulls'
faces at most that far above the true surface; neighbouring pieces share their cut faces, so
the pad sliding across a cut touches both. CoACD's own manifold remeshing is off: the mesh is
checked closed and consistently wound before (with it on, the saddle of the hard suite came out
as 1646 slivers smaller than the pad's contact patch, whose hand-overs dropped the contact).

CoACD needs a closed solid. An open mesh (a sheet: a panel exported as its working face) is
thickened first: its vertices offset behind it (against the normals its winding gives) by
``thickness`` and joined to it along the open boundary.

Source: X. Wei et al., "Approximate convex decomposition for 3D meshes with collision-aware
concavity and tree search", ACM TOG 41(4), 2022; the ``coacd`` package's ``run_coacd``.
"""

from __future__ import annotations

import coacd
import numpy as np

from sim.surfaces.convexity import _edges, vertex_normals

ALGORITHM = "coacd-2"  # bump when the pieces made from the same file and parameters change
SEED = 0  # CoACD samples at random: one seed makes the pieces the same on every machine
SEARCH = {"mcts_iterations": 60, "mcts_nodes": 10, "mcts_max_depth": 2}
"""CoACD's tree search, narrower than its defaults (150, 20, 3): on the 9.6 k-triangle saddle
about half the time for as many pieces within the same tolerance."""

Pieces = list[tuple[np.ndarray, np.ndarray]]
"""Convex pieces: (vertices (V, 3) [m], triangles (F, 3)) each."""


def thicken(
    vertices: np.ndarray, faces: np.ndarray, thickness: float
) -> tuple[np.ndarray, np.ndarray]:
    """A sheet made a closed solid: its faces, the same faces offset by ``thickness`` [m] behind
    them (reversed), and a wall along each open edge.

    Args:
        vertices: (V, 3) [m]; faces: (F, 3), consistently wound (the working side is the one
            their counter-clockwise winding faces).

    Returns:
        vertices (2V, 3) and faces (2F + 2B, 3) of the solid, B open edges.
    """
    nv = len(vertices)
    back = vertices - thickness * vertex_normals(vertices, faces)
    directed, edge_id = _edges(faces)
    boundary = directed[np.bincount(edge_id)[edge_id] == 1]  # (B, 2), in their faces' order
    i, j = boundary[:, 0], boundary[:, 1]
    walls = np.concatenate([np.stack([j, i, i + nv], 1), np.stack([j, i + nv, j + nv], 1)])
    solid_faces = np.concatenate([faces, faces[:, ::-1] + nv, walls])
    return np.vstack([vertices, back]), solid_faces


def decompose(vertices: np.ndarray, faces: np.ndarray, tolerance: float) -> Pieces:
    """Convex pieces of a closed solid (outward winding) within ``tolerance`` [m] of it.

    Takes seconds to minutes (the documentation's table gives figures); cache the result
    (``sim.surfaces.decomposition_cache``).
    """
    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.ascontiguousarray(vertices, float), np.ascontiguousarray(faces, np.int32))
    parts = coacd.run_coacd(
        mesh,
        threshold=tolerance,
        preprocess_mode="off",
        real_metric=True,
        seed=SEED,
        **SEARCH,
    )
    return [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]

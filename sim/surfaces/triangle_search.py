"""Closest points on a triangle mesh, fast enough for a whole run.

The triangles are grouped into leaves of at most :data:`LEAF` by median splits of their
centroids (a flat bounding-volume hierarchy), each leaf bounded by a sphere and a box, and the
leaves into groups of :data:`GROUP` with spheres of their own. A query needs an upper bound on
its answer: the distance to the surface point found for a point beside it (a run's pad
positions come in time order, :meth:`TriangleIndex.closest`), or else to the triangles of the
leaf whose centre is nearest. It then tests only the triangles of the leaves whose group sphere
and box, and whose own box and slab (a flat cylinder about the leaf's mean normal), come
closer than that bound. The pad's centre is 5 cm off the surface: a sphere around a leaf's few
millimetres of triangles lets in every leaf within centimetres of the foot, a box only those
within a few millimetres, and the slab fewer still where the surface is tilted against the
axes. Queries are vectorised over points and chunked (:data:`_CHUNK` elements per temporary
array, small enough to stay in the caches), so memory stays bounded: a 30 s run's 15 000 pad
positions (``MeshSurface.normal_at``, the creases settled) take 0.40-0.46 s against 9 600
triangles and 0.77-0.83 s against 49 000, against 0.75-0.93 and 1.32-1.37 s without the slabs,
with chunks 8 times larger and with a mask assignment per Voronoi region (measured in the same
run, 2026-12-24), instead of the hours of testing every triangle.

The smooth normal there, and the ties on sharp edges: ``sim.surfaces.smooth_normals``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEAF = 4  # triangles per leaf
GROUP = 8  # leaves per group
_CHUNK = 1 << 18  # elements per temporary array (points x leaves, pairs x LEAF)
SEED_EVERY = 32  # the first pass of a query of many points answers one in this many


def _closest_pairwise(
    p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of triangle i to point i (Ericson's Voronoi regions), as barycentric
    weights.

    The regions are tried in Ericson's order (vertices, edges, the face) and the first that
    holds the point wins: written as ``numpy.where`` on the two weights of b and c from the
    last region to the first, so no (M, 3) array is built per region.

    Args:
        p, a, b, c: points and triangle corners, each shape (M, 3).

    Returns:
        squared distances (M,) and barycentric weights of (a, b, c), shape (M, 3).
    """
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("mk,mk->m", ab, ap), np.einsum("mk,mk->m", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("mk,mk->m", ab, bp), np.einsum("mk,mk->m", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("mk,mk->m", ab, cp), np.einsum("mk,mk->m", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    where = np.where
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v, u = vb / denom, vc / denom
        t = 1 - v - u  # inside the face
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        hit = (va <= 0) & (d4 >= d3) & (d5 >= d6)  # edge bc
        t, v, u = where(hit, 0.0, t), where(hit, 1 - s, v), where(hit, s, u)
        s = d2 / (d2 - d6)
        hit = (vb <= 0) & (d2 >= 0) & (d6 <= 0)  # edge ac
        t, v, u = where(hit, 1 - s, t), where(hit, 0.0, v), where(hit, s, u)
        s = d1 / (d1 - d3)
        hit = (vc <= 0) & (d1 >= 0) & (d3 <= 0)  # edge ab
        t, v, u = where(hit, 1 - s, t), where(hit, s, v), where(hit, 0.0, u)
        for hit, corner in (
            ((d6 >= 0) & (d5 <= d6), (0.0, 0.0, 1.0)),  # vertex c
            ((d3 >= 0) & (d4 <= d3), (0.0, 1.0, 0.0)),  # vertex b
            ((d1 <= 0) & (d2 <= 0), (1.0, 0.0, 0.0)),  # vertex a
        ):
            t, v, u = where(hit, corner[0], t), where(hit, corner[1], v), where(hit, corner[2], u)
        w = np.stack([t, v, u], 1)
    w = np.nan_to_num(w, nan=1.0 / 3.0)
    q = w[:, :1] * a + w[:, 1:2] * b + w[:, 2:] * c
    return np.einsum("mk,mk->m", p - q, p - q), w


@dataclass(frozen=True, slots=True)
class TriangleIndex:
    """Leaves of triangles and their bounding spheres, in groups of :data:`GROUP` leaves with
    spheres of their own, for :meth:`closest`.

    Attributes:
        corners: triangle corners [m], shape (F, 3, 3).
        leaves: triangle indices per leaf, shape (K, LEAF) (short leaves repeat a triangle).
        centres, radii: leaf sphere centres [m] (K, 3) and radii [m] (K,).
        lows, highs: leaf boxes' corners [m], (K, 3) each: a thin leaf's box comes much closer
            to its triangles than its sphere does, so a tight bound leaves few leaves in.
        group_centres, group_radii: group spheres [m], (K / GROUP, 3) and (K / GROUP,);
            group g holds leaves g * GROUP to (g + 1) * GROUP - 1.
        group_lows, group_highs: group boxes' corners [m], (K / GROUP, 3) each.
        axes, thickness, spread: each leaf's slab about its sphere centre: a unit axis (K, 3)
            (its faces' mean normal), the leaf's half-thickness along it [m] (K,) and its
            reach across it [m] (K,). The leaf lies in that flat cylinder, whose distance to a
            point bounds the leaf's from below: beside a curved or tilted leaf, much closer
            than its box.
    """

    corners: np.ndarray
    leaves: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    lows: np.ndarray
    highs: np.ndarray
    group_centres: np.ndarray
    group_radii: np.ndarray
    group_lows: np.ndarray
    group_highs: np.ndarray
    axes: np.ndarray
    thickness: np.ndarray
    spread: np.ndarray

    @classmethod
    def build(cls, vertices: np.ndarray, faces: np.ndarray) -> TriangleIndex:
        corners = vertices[faces]
        centroid = corners.mean(axis=1)
        leaves: list[np.ndarray] = []
        stack = [np.arange(len(faces))]
        while stack:  # depth first: neighbouring leaves lie near each other
            idx = stack.pop()
            if len(idx) <= LEAF:
                leaves.append(np.concatenate([idx, np.full(LEAF - len(idx), idx[0])]))
                continue
            pts = centroid[idx]
            axis = int(np.argmax(np.ptp(pts, axis=0)))
            half = len(idx) // 2
            part = np.argpartition(pts[:, axis], half)
            stack += [idx[part[half:]], idx[part[:half]]]
        leaves += [leaves[-1]] * (-len(leaves) % GROUP)
        table = np.array(leaves)
        leaf_points = corners[table].reshape(len(table), -1, 3)
        centres, radii = _spheres(leaf_points)
        lows, highs = leaf_points.min(axis=1), leaf_points.max(axis=1)
        grouped = centres.reshape(-1, GROUP, 3)
        lo = (grouped - radii.reshape(-1, GROUP, 1)).min(axis=1)
        hi = (grouped + radii.reshape(-1, GROUP, 1)).max(axis=1)
        group_centres = 0.5 * (lo + hi)
        group_radii = (
            np.linalg.norm(grouped - group_centres[:, None, :], axis=2) + radii.reshape(-1, GROUP)
        ).max(axis=1)
        group_lows = lows.reshape(-1, GROUP, 3).min(axis=1)
        group_highs = highs.reshape(-1, GROUP, 3).max(axis=1)
        # Any unit axis gives a true bound; the faces' mean normal gives a thin slab.
        leaf_corners = corners[table]  # (K, LEAF, 3, 3)
        face_normals = np.cross(
            leaf_corners[:, :, 1] - leaf_corners[:, :, 0],
            leaf_corners[:, :, 2] - leaf_corners[:, :, 0],
        ).sum(axis=1)
        length = np.linalg.norm(face_normals, axis=1, keepdims=True)
        axes = np.where(length > 0.0, face_normals / np.maximum(length, 1e-300), (0.0, 0.0, 1.0))
        offsets = leaf_points - centres[:, None, :]
        along = np.einsum("kpj,kj->kp", offsets, axes)
        across = offsets - along[:, :, None] * axes[:, None, :]
        thickness = np.abs(along).max(axis=1)
        spread = np.linalg.norm(across, axis=2).max(axis=1)
        return cls(
            corners,
            table,
            centres,
            radii,
            lows,
            highs,
            group_centres,
            group_radii,
            group_lows,
            group_highs,
            axes,
            thickness,
            spread,
        )

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The closest surface point to each point.

        Many points (a run's pad positions, in time order) are answered in two passes: every
        :data:`SEED_EVERY`-th first, then each point with the distance to the answer of the
        seeds beside it as its bound. That is a surface point, so the bound holds whatever the
        order, and for points in time order it is within a fraction of a millimetre of the
        answer: far fewer leaves come within it than within the nearest leaf's.

        Args:
            p: points [m], shape (N, 3).

        Returns:
            closest points [m] (N, 3), their triangle (N,), barycentric weights (N, 3).
        """
        n = len(p)
        bound = None
        if n >= 4 * SEED_EVERY:
            seeds, _, _ = self.closest(p[::SEED_EVERY])
            i = np.arange(n) // SEED_EVERY
            after = np.minimum(i + 1, len(seeds) - 1)
            bound = np.minimum(
                np.linalg.norm(p - seeds[i], axis=1), np.linalg.norm(p - seeds[after], axis=1)
            )
        points, face, weights = np.empty((n, 3)), np.empty(n, dtype=np.int64), np.empty((n, 3))
        step = max(1, _CHUNK // (len(self.group_centres) + GROUP))
        for lo in range(0, n, step):
            sl = slice(lo, min(lo + step, n))
            points[sl], face[sl], weights[sl] = self._closest_chunk(
                p[sl], None if bound is None else bound[sl]
            )
        return points, face, weights

    def _closest_chunk(
        self, p: np.ndarray, known: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = len(p)
        group_d2 = _squared_distances(p, self.group_centres)  # (m, G)
        if known is None:
            # An upper bound on each answer: the triangles of the nearest leaf of the nearest
            # group.
            near_group = np.argmin(group_d2, axis=1)
            members = near_group[:, None] * GROUP + np.arange(GROUP)  # (m, GROUP)
            leaf_d2 = ((p[:, None, :] - self.centres[members]) ** 2).sum(axis=2)
            near_leaf = members[np.arange(m), np.argmin(leaf_d2, axis=1)]
            d2, _, _ = self._test(np.arange(m), near_leaf, p)
            known = np.sqrt(d2.reshape(m, LEAF).min(axis=1))
        bound = known * (1.0 + 1e-9) + 1e-9
        # Groups whose sphere and box, then leaves whose box, come within the bound can hold
        # the answer.
        reach = bound[:, None] + self.group_radii[None, :]
        rows, groups = np.nonzero(group_d2 <= reach * reach)
        keep = (
            _box_d2(p[rows], self.group_lows[groups], self.group_highs[groups]) <= bound[rows] ** 2
        )
        rows, groups = rows[keep], groups[keep]
        members = groups[:, None] * GROUP + np.arange(GROUP)  # (P, GROUP)
        at = p[rows, None, :]
        box_d2 = _box_d2(at, self.lows[members], self.highs[members])
        slab = (self.centres, self.axes, self.thickness, self.spread)
        slab_d2 = _slab_d2(at, *(part[members] for part in slab))
        hit_row, hit_col = np.nonzero(np.maximum(box_d2, slab_d2) <= (bound * bound)[rows, None])
        rows, leaves = rows[hit_row], members[hit_row, hit_col]
        best_d2 = np.full(m, np.inf)
        best_face = np.zeros(m, dtype=np.int64)
        best_w = np.zeros((m, 3))
        step = max(1, _CHUNK // LEAF)
        for lo in range(0, len(rows), step):
            r, lf = rows[lo : lo + step], leaves[lo : lo + step]
            d2, tri, w = self._test(r, lf, p)
            q = np.repeat(r, LEAF)  # non-decreasing: np.nonzero gives rows in order
            # Each point's nearest triangle in this chunk: the first of its smallest distances.
            start = np.flatnonzero(np.r_[True, q[1:] != q[:-1]])
            least = np.minimum.reduceat(d2, start)
            at = np.flatnonzero(d2 == np.repeat(least, np.diff(np.r_[start, len(q)])))
            first = at[np.r_[True, q[at][1:] != q[at][:-1]]]
            better = d2[first] < best_d2[q[first]]
            take = first[better]
            best_d2[q[take]] = d2[take]
            best_face[q[take]] = tri[take]
            best_w[q[take]] = w[take]
        points = np.einsum("mk,mkj->mj", best_w, self.corners[best_face])
        return points, best_face, best_w

    def _test(
        self, rows: np.ndarray, leaves: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every triangle of leaf ``leaves[i]`` against point ``p[rows[i]]``, flat."""
        tri = self.leaves[leaves].ravel()
        c = self.corners[tri]
        d2, w = _closest_pairwise(np.repeat(p[rows], LEAF, axis=0), c[:, 0], c[:, 1], c[:, 2])
        return d2, tri, w


def _spheres(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding spheres (centre of the box, farthest point) of point sets (K, P, 3)."""
    centres = 0.5 * (points.min(axis=1) + points.max(axis=1))
    return centres, np.linalg.norm(points - centres[:, None, :], axis=2).max(axis=1)


def _box_d2(p: np.ndarray, lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
    """Squared distances of points to boxes (broadcast over the leading axes), a lower bound on
    the distance to anything inside."""
    outside = np.maximum(lows - p, 0.0) + np.maximum(p - highs, 0.0)
    return (outside * outside).sum(axis=-1)


def _slab_d2(
    p: np.ndarray, centres: np.ndarray, axes: np.ndarray, thickness: np.ndarray, spread: np.ndarray
) -> np.ndarray:
    """Squared distances of points to flat cylinders (centre, unit axis, half-thickness, radius;
    broadcast over the leading axes), a lower bound on the distance to anything inside."""
    offset = p - centres
    along = (offset * axes).sum(axis=-1)
    across = offset - along[..., None] * axes
    a = np.maximum(np.abs(along) - thickness, 0.0)
    b = np.maximum(np.sqrt((across * across).sum(axis=-1)) - spread, 0.0)
    return a * a + b * b


def _squared_distances(p: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """|p_i - c_j|^2, shape (N, K), as one matrix product."""
    d2 = (p * p).sum(axis=1)[:, None] - 2.0 * (p @ centres.T)
    return np.maximum(d2 + (centres * centres).sum(axis=1)[None, :], 0.0)

"""Mesh file readers (ASCII and binary STL, Wavefront OBJ) and vertex welding."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from sim.errors import SurfaceError
from sim.surfaces.pose import _EPS

MAX_MESH_BYTES = 256 << 20  # a mesh file at most [bytes] (a 10 k-triangle binary STL is 0.5 MB)


def _checked_size(path: Path) -> None:
    size = path.stat().st_size
    if size > MAX_MESH_BYTES:
        raise SurfaceError(
            f"MeshSurface.path = '{path}': {size} bytes, allowed at most {MAX_MESH_BYTES}"
        )


def _read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of an ASCII or binary STL as (corners (3F, 3), faces (F, 3)), unwelded."""
    _checked_size(path)
    raw = path.read_bytes()
    head = raw[:1024].lower()
    ascii_like = head.lstrip().startswith(b"solid") and b"facet" in head and b"vertex" in head
    if not ascii_like and len(raw) >= 84:
        (count,) = struct.unpack_from("<I", raw, 80)
        if count > 0 and len(raw) == 84 + 50 * count:
            records = np.frombuffer(
                raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                count=count, offset=84,
            )  # fmt: skip
            corners = records["v"].astype(float).reshape(-1, 3)
            return corners, np.arange(len(corners)).reshape(-1, 3)
    if not ascii_like:
        raise SurfaceError(f"MeshSurface.path = '{path}' is neither an ASCII nor a binary STL")
    rows: list[list[float]] = []
    for number, line in enumerate(raw.decode("ascii", errors="replace").splitlines(), start=1):
        words = line.split()
        if words and words[0].lower() == "vertex":
            try:
                rows.append([float(w) for w in words[1:4]])
            except ValueError:
                raise SurfaceError(
                    f"MeshSurface.path = '{path}': STL line {number}: allowed 'vertex' and "
                    "three numbers"
                ) from None
    if not rows or len(rows) % 3:
        raise SurfaceError(
            f"MeshSurface.path = '{path}': {len(rows)} STL vertices, need 3 per facet (>= 1)"
        )
    return np.array(rows, dtype=float), np.arange(len(rows)).reshape(-1, 3)


def _weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than 1e-7 x the mesh size; drop faces that lose a corner."""
    used = np.unique(faces)
    diag = float(np.linalg.norm(np.ptp(vertices[used], axis=0)))
    quantum = 1e-7 * max(diag, _EPS)
    _, first, inverse = np.unique(
        np.round(vertices / quantum).astype(np.int64), axis=0, return_index=True,
        return_inverse=True,
    )  # fmt: skip
    faces = inverse.reshape(-1)[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(len(first), -1)
    remap[used] = np.arange(len(used))
    return vertices[first[used]], remap[faces]


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangulated faces (fans of polygons) of a Wavefront OBJ."""
    _checked_size(path)
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        words = line.split()
        if not words:
            continue
        try:
            if words[0] == "v":
                vertices.append([float(w) for w in words[1:4]])
            elif words[0] == "f":
                idx = [int(w.split("/")[0]) for w in words[1:]]
                idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]
                faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
        except ValueError:
            raise SurfaceError(
                f"MeshSurface.path = '{path}': OBJ line {number}: allowed 'v' and numbers, or "
                "'f' and vertex indices"
            ) from None
    if not vertices or not faces:
        raise SurfaceError(f"MeshSurface.path = '{path}': OBJ has no vertices or no faces")
    f = np.array(faces, dtype=int)
    if f.min() < 0 or f.max() >= len(vertices):
        raise SurfaceError(f"MeshSurface.path = '{path}': OBJ face index out of range")
    return np.array(vertices, dtype=float), f

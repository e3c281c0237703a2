"""Mesh files (STL, OBJ, PLY, GLB / glTF) read with trimesh, within bounds, and vertex welding.

A file is read once, as bytes (its hash keys the decomposition cache), bounded in size
(:data:`MAX_MESH_BYTES`) and in triangles (:data:`MAX_MESH_TRIANGLES`: counted from the header
or the text before trimesh parses it where the format allows, and after), and once scaled in
extent and distance from its origin (:func:`scaled`). Nothing outside the
file is read: a glTF may hold its buffers only inline (``data:`` URIs) and an OBJ's material
library is ignored. A refusal names the file and the bound or the format, never the file's
contents.
"""

from __future__ import annotations

import io
import json
import re
import struct
from pathlib import Path

import numpy as np
import trimesh

from sim.errors import SurfaceError
from sim.surfaces.pose import _EPS, _fail

MAX_MESH_BYTES = 256 << 20  # a mesh file at most [bytes] (a 10 k-triangle binary STL is 0.5 MB)
MAX_MESH_TRIANGLES = 1_000_000  # triangles at most in a mesh file
MAX_MESH_EXTENT = 1000.0  # the largest side of a mesh's box, scaled [m]
MAX_MESH_REACH = 1e6  # how far a scaled mesh's vertices may lie from its own origin [m]
FORMATS = {".stl": "stl", ".obj": "obj", ".ply": "ply", ".glb": "glb", ".gltf": "gltf"}
"""File suffix (any case) -> trimesh's file type."""

_STL_HINT = " (neither an ASCII nor a binary STL)"
_PLY_COUNT = re.compile(rb"^element\s+(vertex|face)\s+(\d+)\s*$", re.MULTILINE)


def read_mesh_bytes(path: Path) -> bytes:
    """The file's bytes, refused past :data:`MAX_MESH_BYTES`."""
    size = path.stat().st_size
    if size > MAX_MESH_BYTES:
        raise SurfaceError(
            f"MeshSurface.path = '{path}': {size} bytes, allowed at most {MAX_MESH_BYTES}"
        )
    return path.read_bytes()


def parse_mesh(raw: bytes, suffix: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [file units] and triangles (F, 3) of a mesh file's bytes.

    Args:
        raw: the file's bytes (:func:`read_mesh_bytes`).
        suffix: its suffix, a key of :data:`FORMATS` (lower case).
        path: the file, for messages only.

    Raises:
        SurfaceError: not a readable file of that format, more triangles than allowed, or no
            triangles.
    """
    kind = FORMATS[suffix]
    declared = _declared_triangles(raw, kind, path)
    _check_count(declared, path)
    try:
        loaded = trimesh.load(
            io.BytesIO(raw), file_type=kind, force="mesh", process=False, resolver=None
        )
    except Exception as exc:  # trimesh raises anything on a bad file; its text may quote it
        raise SurfaceError(
            f"MeshSurface.path = '{path}' could not be read as {kind.upper()} "
            f"({type(exc).__name__}){_STL_HINT if kind == 'stl' else ''}"
        ) from None
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float)
    _check_count(len(faces), path)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0 or vertices.shape[1:] != (3,):
        raise SurfaceError(
            f"MeshSurface.path = '{path}': the {kind.upper()} has no triangles"
            f"{_STL_HINT if kind == 'stl' else ''}"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise SurfaceError(f"MeshSurface.path = '{path}': a face index is out of range")
    if not np.all(np.isfinite(vertices[np.unique(faces)])):
        raise SurfaceError(f"MeshSurface.path = '{path}': a vertex is not a finite number")
    return vertices, faces


def _check_count(count: int, path: Path) -> None:
    if count > MAX_MESH_TRIANGLES:
        raise SurfaceError(
            f"MeshSurface.path = '{path}': {count} triangles, allowed at most {MAX_MESH_TRIANGLES}"
        )


def _declared_triangles(raw: bytes, kind: str, path: Path) -> int:
    """Triangles the file declares or spells before any parsing (0 where the format does not
    tell): a binary STL's header count, a PLY's face element, a glTF's index accessors, the
    facets of an ASCII STL and the faces of an OBJ (each polygon counted as one)."""
    if kind == "stl":
        if len(raw) >= 84 and not raw[:1024].lstrip().lower().startswith(b"solid"):
            (count,) = struct.unpack_from("<I", raw, 80)
            return int(count)
        return raw.count(b"facet normal")
    if kind == "obj":
        return raw.count(b"\nf ") + raw.startswith(b"f ")
    if kind == "ply":
        head = raw[: raw.find(b"end_header") if b"end_header" in raw else 4096]
        counts = {m.group(1): int(m.group(2)) for m in _PLY_COUNT.finditer(head)}
        return max(counts.get(b"face", 0), counts.get(b"vertex", 0) // 3)
    return _gltf_declared(raw, kind, path)


def _gltf_declared(raw: bytes, kind: str, path: Path) -> int:
    """The glTF's largest accessor count / 3; refuses buffers outside the file."""
    try:
        if kind == "glb":
            if len(raw) < 20 or raw[:4] != b"glTF":
                raise ValueError
            (length,) = struct.unpack_from("<I", raw, 12)
            doc = json.loads(raw[20 : 20 + length])
        else:
            doc = json.loads(raw)
        buffers = doc.get("buffers", [])
        accessors = doc.get("accessors", [])
        uris = [b.get("uri") for b in buffers if isinstance(b, dict)]
        counts = [int(a.get("count", 0)) for a in accessors if isinstance(a, dict)]
    except (ValueError, TypeError, AttributeError, RecursionError):
        raise SurfaceError(
            f"MeshSurface.path = '{path}' could not be read as {kind.upper()} (its JSON)"
        ) from None
    for uri in uris:
        if uri is not None and not (isinstance(uri, str) and uri.startswith("data:")):
            raise SurfaceError(
                f"MeshSurface.path = '{path}': a glTF buffer lies outside the file; allowed "
                "only a GLB or a glTF with its buffers inline (data: URIs)"
            )
    return max(counts, default=0) // 3


def scaled(vertices: np.ndarray, faces: np.ndarray, scale: float, path: Path) -> np.ndarray:
    """The vertices in metres (times ``scale``), refused when the faces' vertices span more than
    :data:`MAX_MESH_EXTENT` or lie farther than :data:`MAX_MESH_REACH` from the origin (an
    overflow of the product included)."""
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
        vertices = vertices * scale
        used = vertices[np.unique(faces)] if len(faces) else vertices[:0]
        extent = float(np.ptp(used, axis=0).max()) if len(used) else 0.0
    if not extent <= MAX_MESH_EXTENT:  # also inf and NaN from a scale that overflows
        mm = scale == 1.0 and extent <= 1e6
        hint = " (a file in millimetres takes scale = 0.001)" if mm else ""
        raise _fail(
            "MeshSurface",
            "scale",
            scale,
            f"the mesh scaled by it spans {extent:.3g} m, at most {MAX_MESH_EXTENT:g} m{hint}",
        )
    reach = float(np.abs(used).max()) if len(used) else 0.0
    if not reach <= MAX_MESH_REACH:
        raise _fail(
            "MeshSurface",
            "path",
            str(path),
            f"the mesh lies {reach:.3g} m from its own origin, at most {MAX_MESH_REACH:g} m "
            "(export it near its origin and place it with pos)",
        )
    return vertices


def weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than 1e-7 x the mesh size; drop faces that lose a corner."""
    used = np.unique(faces)
    diag = float(np.linalg.norm(np.ptp(vertices[used], axis=0)))
    quantum = 1e-7 * max(diag, _EPS)
    cells = np.ascontiguousarray(np.round(vertices / quantum).astype(np.int64))
    _, first, inverse = np.unique(
        cells.view(np.dtype((np.void, 24))).ravel(), return_index=True, return_inverse=True
    )
    faces = inverse.reshape(-1)[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(len(first), -1)
    remap[used] = np.arange(len(used))
    return vertices[first[used]], remap[faces]

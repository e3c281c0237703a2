"""The scenario's surfaces as drawable meshes, parsed from the description's scenario TOML.

The console never imports ``sim``: this module reads ``[[world.surfaces]]`` with ``tomllib``,
with the keys, defaults, local frames and pose convention of ``transport.wire.surface_schema``
(the simulator's own). Each shape keeps its mesh in local coordinates plus its pose; a ``mesh``
is not drawn (the file lives with the controller), a note says so.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from transport.wire.surface_schema import DEFAULTS, ZERO_RPY, rpy_matrix
from transport.wire.toml_bounds import toml_problem

SEGMENTS = 48  # around a pipe or cylinder
SPHERE_RINGS = 24
WAVY_STEP = 0.01  # grid spacing of a drawn wavy panel [m]
WAVY_MAX_CELLS = 200  # per side


@dataclass(frozen=True)
class Shape:
    """One drawable surface.

    Attributes:
        index: position in ``[[world.surfaces]]``.
        kind: the scenario's kind (pipe, plane, sphere, cylinder, wavy_panel).
        position: origin of the local frame in the world [m], (3,).
        rotation: local-to-world rotation, (3, 3).
        vertices: mesh vertices in the local frame [m], (N, 3) float32.
        faces: triangles, (M, 3) uint32.
        params: the kind's dimensions after defaults (radius, length, size, ...).
    """

    index: int
    kind: str
    position: np.ndarray
    rotation: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    params: dict[str, Any]

    @property
    def wxyz(self) -> np.ndarray:
        """The rotation as a unit quaternion (w, x, y, z)."""
        return matrix_wxyz(self.rotation)

    def world_vertices(self) -> np.ndarray:
        """The mesh vertices in the world [m], (N, 3)."""
        return self.vertices.astype(float) @ self.rotation.T + self.position


def matrix_wxyz(R: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion (w, x, y, z), w >= 0."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[0] < 0 else out


# --- meshes in the local frame -----------------------------------------------------------------


def tube_mesh(radius: float, length: float, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """A capped cylinder of ``radius`` and ``length`` centred on the origin along ``axis``
    (0 = x, 2 = z)."""
    a = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    u, v = radius * np.cos(a), radius * np.sin(a)
    rings = []
    for h in (-0.5 * length, 0.5 * length):
        ring = np.zeros((SEGMENTS, 3))
        ring[:, axis] = h
        others = [k for k in range(3) if k != axis]
        if axis == 0:  # (y, z) = (u, v): x, y, z right-handed about +x
            ring[:, 1], ring[:, 2] = u, v
        else:
            ring[:, others[0]], ring[:, others[1]] = u, v
        rings.append(ring)
    centres = np.zeros((2, 3))
    centres[0, axis], centres[1, axis] = -0.5 * length, 0.5 * length
    verts = np.vstack([rings[0], rings[1], centres])
    n = SEGMENTS
    c0, c1 = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i), (c0, j, i), (c1, n + i, n + j)]
    return verts.astype(np.float32), np.array(faces, dtype=np.uint32)


def box_mesh(lo: Any, hi: Any) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box from corner ``lo`` to corner ``hi``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    verts = np.array(
        [[(hi if (k >> d) & 1 else lo)[d] for d in range(3)] for k in range(8)], dtype=np.float32
    )
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    faces = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return verts, np.array(faces, dtype=np.uint32)


def sphere_mesh(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere of ``radius`` about the origin."""
    rings, segs = SPHERE_RINGS, SEGMENTS
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segs, endpoint=False)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    verts = radius * np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    faces = []
    for i in range(rings):
        for j in range(segs):
            a, b = i * segs + j, i * segs + (j + 1) % segs
            c, d = a + segs, b + segs
            faces += [(a, c, d), (a, d, b)]
    return verts.reshape(-1, 3).astype(np.float32), np.array(faces, dtype=np.uint32)


def wavy_height(x: np.ndarray, y: np.ndarray, amplitude: float, wavelength: float) -> np.ndarray:
    """``amplitude * sin(2 pi x / wavelength) * cos(2 pi y / wavelength)`` (sim's formula)."""
    k = 2.0 * np.pi / wavelength
    return amplitude * np.sin(k * x) * np.cos(k * y)


def wavy_mesh(size: Any, amplitude: float, wavelength: float) -> tuple[np.ndarray, np.ndarray]:
    """The height field over ``size`` (full sides along local x, y), one sheet."""
    sx, sy = float(size[0]), float(size[1])
    step = min(WAVY_STEP, wavelength / 16.0)
    nx = int(min(max(math.ceil(sx / step), 2), WAVY_MAX_CELLS))
    ny = int(min(max(math.ceil(sy / step), 2), WAVY_MAX_CELLS))
    X, Y = np.meshgrid(np.linspace(-sx / 2, sx / 2, nx + 1), np.linspace(-sy / 2, sy / 2, ny + 1),
                       indexing="ij")  # fmt: skip
    Z = wavy_height(X, Y, amplitude, wavelength)
    verts = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return verts.astype(np.float32), faces.astype(np.uint32)


# --- the scenario ------------------------------------------------------------------------------


def _vec(table: dict[str, Any], key: str, n: int, default: Any = None) -> np.ndarray:
    value = table.get(key, default)
    if value is None:
        raise ValueError(f"{key} is required")
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{key} = {value!r}: expected {n} finite numbers")
    return arr


def _length(table: dict[str, Any], key: str, default: float | None = None) -> float:
    value = table.get(key, default)
    if value is None:
        raise ValueError(f"{key} is required")
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ValueError(f"{key} = {value!r}: expected a number > 0")
    return float(value)


def surface_shape(index: int, table: dict[str, Any]) -> Shape | None:
    """One ``[[world.surfaces]]`` table as a Shape; None for a ``mesh`` (not drawn).

    Raises:
        ValueError: unknown kind or a missing / malformed key.
    """
    kind = table.get("kind")
    pos = _vec(table, "pos", 3)
    defaults = DEFAULTS.get(str(kind), {})
    R = rpy_matrix(_vec(table, "rpy", 3, defaults.get("rpy", ZERO_RPY)))
    params: dict[str, Any]
    if kind == "pipe":
        params = {
            "radius": _length(table, "radius", defaults["radius"]),
            "length": _length(table, "length", defaults["length"]),
        }
        verts, faces = tube_mesh(params["radius"], params["length"], axis=0)
    elif kind == "cylinder":
        params = {"radius": _length(table, "radius"), "length": _length(table, "length")}
        verts, faces = tube_mesh(params["radius"], params["length"], axis=2)
    elif kind == "sphere":
        R = np.eye(3)
        params = {"radius": _length(table, "radius")}
        verts, faces = sphere_mesh(params["radius"])
    elif kind == "plane":
        size = _vec(table, "size", 2, defaults["size"])
        params = {
            "size": size.tolist(),
            "thickness": _length(table, "thickness", defaults["thickness"]),
        }
        half = size / 2
        verts, faces = box_mesh((-half[0], -half[1], -params["thickness"]), (half[0], half[1], 0))
    elif kind == "wavy_panel":
        size = _vec(table, "size", 2, defaults["size"])
        params = {
            "size": size.tolist(),
            "amplitude": _length(table, "amplitude", defaults["amplitude"]),
            "wavelength": _length(table, "wavelength", defaults["wavelength"]),
        }
        verts, faces = wavy_mesh(size, params["amplitude"], params["wavelength"])
    elif kind == "mesh":
        return None
    else:
        raise ValueError(f"kind = {kind!r}: not a surface kind")
    return Shape(index, str(kind), pos, R, verts, faces, params)


def parse_scenario(text: str) -> tuple[list[Shape], list[str]]:
    """The drawable surfaces of a scenario TOML, and notes on what is not drawn.

    Never raises: a bad file or surface becomes a note.
    """
    if problem := toml_problem(text):
        return [], [f"scenario TOML refused: {problem}"]
    try:
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        return [], [f"scenario TOML unreadable: {exc}"]
    world = doc.get("world", {})
    surfaces = world.get("surfaces", []) if isinstance(world, dict) else []
    shapes: list[Shape] = []
    notes: list[str] = []
    for i, table in enumerate(surfaces if isinstance(surfaces, list) else []):
        if not isinstance(table, dict):
            notes.append(f"world.surfaces[{i}]: not a table")
            continue
        try:
            shape = surface_shape(i, table)
        except (ValueError, TypeError) as exc:
            notes.append(f"world.surfaces[{i}]: not drawn: {exc}")
            continue
        if shape is None:
            notes.append(f"world.surfaces[{i}] (mesh {table.get('path', '?')!r}): not drawn")
        else:
            shapes.append(shape)
    return shapes, notes

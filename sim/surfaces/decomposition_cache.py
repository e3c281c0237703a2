"""The convex pieces of a mesh, cached beside it so that a second run starts at once.

The cache lives in ``.omnisurf-cache/`` in the mesh file's directory, one ``.npz`` per mesh and
parameters: its name carries the key, the SHA-256 of the file's bytes and of every parameter the
pieces depend on (scale, tolerance, thickness, the algorithm's and CoACD's versions), and the
file stores the key again. It is written to a temporary file in the same directory and renamed
over (atomic: a reader sees the old file or the new one, never half of one). A file that does not
load, holds another key or pieces that are not finite triangle meshes is ignored and rebuilt; one
that cannot be written (a read-only directory) leaves the run uncached, with a warning.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np

from sim.surfaces.decomposition import ALGORITHM, SEARCH, Pieces

CACHE_DIR = ".omnisurf-cache"
MAX_CACHE_BYTES = 256 << 20  # a cache file larger than this is not read


def cache_key(raw: bytes, parameters: dict[str, float | str]) -> str:
    """SHA-256 (hex) of the file's bytes and of the parameters the pieces depend on."""
    try:
        version = metadata.version("coacd")
    except metadata.PackageNotFoundError:
        version = "unknown"
    head = json.dumps(
        {**parameters, **SEARCH, "algorithm": ALGORITHM, "coacd": version}, sort_keys=True
    )
    return hashlib.sha256(hashlib.sha256(raw).digest() + head.encode()).hexdigest()


def cache_path(mesh_path: Path, key: str) -> Path:
    """Where the pieces of ``mesh_path`` under ``key`` are cached."""
    return mesh_path.parent / CACHE_DIR / f"{mesh_path.name}.{key[:24]}.npz"


def cached_pieces(mesh_path: Path, key: str, build: Callable[[], Pieces]) -> Pieces:
    """The pieces from the cache, or ``build()`` and cache them."""
    path = cache_path(mesh_path, key)
    pieces = _load(path, key)
    if pieces is not None:
        return pieces
    pieces = build()
    try:
        _store(path, key, pieces)
    except OSError as exc:
        warnings.warn(
            f"the convex pieces of '{mesh_path}' are not cached ({exc.strerror}): the next run "
            "decomposes the mesh again",
            RuntimeWarning,
            stacklevel=2,
        )
    return pieces


def _load(path: Path, key: str) -> Pieces | None:
    try:
        if path.stat().st_size > MAX_CACHE_BYTES:
            return None
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            vertices, faces = data["vertices"], data["faces"]
            nv, nf = data["vertex_counts"], data["face_counts"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    ok = (
        vertices.ndim == 2
        and vertices.shape[1:] == (3,)
        and faces.ndim == 2
        and faces.shape[1:] == (3,)
        and nv.ndim == nf.ndim == 1
        and len(nv) == len(nf) > 0
        and np.all(nv >= 4)
        and np.all(nf >= 4)
        and int(nv.sum()) == len(vertices)
        and int(nf.sum()) == len(faces)
        and bool(np.all(np.isfinite(vertices)))
    )
    if not ok:
        return None
    pieces: Pieces = []
    for v, f in zip(
        np.split(vertices.astype(float), np.cumsum(nv)[:-1]),
        np.split(faces.astype(np.int64), np.cumsum(nf)[:-1]),
        strict=True,
    ):
        if f.min() < 0 or f.max() >= len(v):
            return None
        pieces.append((v, f))
    return pieces


def _store(path: Path, key: str, pieces: Pieces) -> None:
    path.parent.mkdir(exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out:
            np.savez(
                out,
                key=np.array(key),
                vertices=np.concatenate([v for v, _ in pieces]),
                faces=np.concatenate([f for _, f in pieces]),
                vertex_counts=np.array([len(v) for v, _ in pieces]),
                face_counts=np.array([len(f) for _, f in pieces]),
            )
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

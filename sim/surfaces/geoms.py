"""MuJoCo geoms of a surface: the names a surface adds to a spec, and the static world geom."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from sim.surfaces.pose import _quat

_SURFACE_RGBA = (0.55, 0.62, 0.70, 1.0)
_FIXTURE_RGBA = (0.45, 0.35, 0.25, 1.0)


class SurfaceGeoms(NamedTuple):
    """Names of the geoms a surface added to a spec.

    Attributes:
        working: geoms of the surface itself (what ``normal_at`` describes).
        fixtures: other collidable geoms that belong to it (e.g. a pipe's supports).
    """

    working: tuple[str, ...]
    fixtures: tuple[str, ...] = ()


def _add_geom(
    spec: mujoco.MjSpec,
    name: str,
    gtype: mujoco.mjtGeom,
    pos: np.ndarray,
    rot: np.ndarray,
    rgba: tuple[float, ...],
    size: tuple[float, ...] | np.ndarray = (0.0, 0.0, 0.0),
) -> str:
    """A static, collidable world geom whose contact parameters yield to the pad's."""
    geom = spec.worldbody.add_geom()
    geom.name = name
    geom.type = gtype
    geom.size = np.asarray(size, dtype=float)
    geom.pos = np.asarray(pos, dtype=float)
    geom.quat = _quat(rot)
    geom.rgba = np.asarray(rgba, dtype=float)
    geom.contype = 1
    geom.conaffinity = 1
    # Lower priority than the pad (0): the pad's friction, solref and solimp govern the contact.
    geom.priority = -1
    return name

"""The pad's exact contact with a mesh collided as ``concave = "exact"``.

Each such surface owns :data:`PROXIES` contact planes, mocap bodies that collide with the pad
alone. Before every physics step :meth:`PadContact.update` asks the mesh where a sphere of the
pad's radius at the pad's centre touches it (``sim.surfaces.sphere_contact``) and puts one
plane tangent at each contact point, the rest far below the world. MuJoCo then collides the
pad's sphere with those planes as with any plane: the contact's depth, friction, solver
parameters and forces are its own, and the pad touches the surface the mesh describes, not the
hulls of convex pieces of it.

A plane stands for the surface near its contact point to second order: the pad's centre may
move :data:`MOVE` before the planes are placed again, by which the surface departs from the
plane by curvature × MOVE² / 2 (under 0.1 µm on a radius of 0.3 m) and its normal by
curvature × MOVE (0.04°). The pad's centre is read after the previous step's kinematics (one
physics step old: 0.05 mm at 5 cm/s).

The planes are mocap bodies: their velocity is zero, as the real surface's is, so the pad's
friction acts on its own sliding velocity.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.surfaces import MeshSurface
from sim.surfaces.contact_planes import PARK, PROXIES
from sim.surfaces.sphere_contact import SphereContacts

MOVE = 3e-4
"""How far [m] the pad's centre may move before the planes are placed again."""

MARGIN = 0.005
"""Contacts are looked for while the pad's centre is within its radius plus this [m]."""


class _Surface:
    """One exact surface's planes and its contact query, in the mesh's frame."""

    def __init__(
        self, surface: MeshSurface, mocap: list[int], radius: float, data: mujoco.MjData
    ) -> None:
        self.query = SphereContacts(
            surface.local_vertices, surface.local_faces, surface.local_corner_normals, radius
        )
        self.origin, self.rot = surface.frame
        self.mocap = mocap
        lo, hi = surface.local_vertices.min(axis=0), surface.local_vertices.max(axis=0)
        self.lo, self.hi = lo, hi
        self.used = 0
        for j in mocap:
            data.mocap_pos[j] = PARK
            data.mocap_quat[j] = (1.0, 0.0, 0.0, 0.0)


class PadContact:
    """Places the contact planes of a world's exact surfaces (see the module).

    Args:
        model, data: the compiled world.
        surfaces: its surfaces, in order.
        pad_geom_id: the pad's sphere.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        surfaces: tuple[object, ...],
        pad_geom_id: int,
    ) -> None:
        self.radius = float(model.geom_size[pad_geom_id][0])
        self.pad = pad_geom_id
        self._surfaces: list[_Surface] = []
        for k, s in enumerate(surfaces):
            if isinstance(s, MeshSurface) and s.exact_contact:
                bodies = [
                    mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"surface{k}/contact{j}")
                    for j in range(PROXIES)
                ]
                mocap = [int(model.body_mocapid[b]) for b in bodies]
                self._surfaces.append(_Surface(s, mocap, self.radius, data))
        self._last = np.full(3, math.inf)
        self.updates = 0

    def __bool__(self) -> bool:
        return bool(self._surfaces)

    def update(self, data: mujoco.MjData) -> None:
        """Places the planes for the pad where it is (before a physics step)."""
        centre = data.geom_xpos[self.pad]
        d = centre - self._last
        if float(d @ d) < MOVE * MOVE:
            return
        self._last = centre.copy()
        self.updates += 1
        within = self.radius + MARGIN
        for s in self._surfaces:
            local = s.rot.T @ (centre - s.origin)
            gap = np.maximum(np.maximum(s.lo - local, local - s.hi), 0.0)
            found = s.query.contacts(local, within) if float(gap @ gap) <= within**2 else []
            used = min(len(found), PROXIES)
            for j, contact in enumerate(found[:used]):
                data.mocap_pos[s.mocap[j]] = s.origin + s.rot @ contact.point
                data.mocap_quat[s.mocap[j]] = _quat_z_to(s.rot @ contact.normal)
            for j in range(used, s.used):
                data.mocap_pos[s.mocap[j]] = PARK
                data.mocap_quat[s.mocap[j]] = (1.0, 0.0, 0.0, 0.0)
            s.used = used


def _quat_z_to(n: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) turning +z onto the unit vector ``n`` (the shortest way)."""
    nx, ny, nz = float(n[0]), float(n[1]), float(n[2])
    if nz < -1.0 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    w, x, y = 1.0 + nz, -ny, nx
    norm = math.sqrt(w * w + x * x + y * y)
    return (w / norm, x / norm, y / norm, 0.0)

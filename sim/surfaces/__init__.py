"""Surfaces the tool presses on: their description, their MuJoCo geometry and their true normals.

Every surface is a frozen dataclass with keyword-only fields, validated when it is made (a bad
field raises :class:`~sim.errors.SurfaceError` naming the field, its value and what is allowed).

Pose convention (every surface): ``pos`` (3,) [m] is the origin of the surface's local frame in
the world, ``rpy`` (3,) [rad] its roll, pitch, yaw about the fixed world axes X, then Y, then Z,
so ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` maps local to world coordinates.

Local frames:

* :class:`Pipe`: origin at the centre of the pipe axis, axis along local x. ``pos[2]`` is the axis
  height (the paper's pipe: 0.9 m); there is no separate axis-height field.
* :class:`Plane`: origin at the centre of the working face, working face normal = local +z (the
  panel's thickness lies behind it, along local -z).
* :class:`Sphere`: origin at the centre.
* :class:`Cylinder`: origin at the centre, axis along local z (MuJoCo's convention).
* :class:`WavyPanel`: origin at the centre of the mean plane, wave height along local +z.
* :class:`MeshSurface`: the mesh file's own coordinates (times ``scale``).

MuJoCo collides a mesh geom through its convex hull, so :class:`MeshSurface` checks convexity and
collides a concave (or open) mesh as convex pieces (CoACD, cached beside the file), or as a height
field, or refuses it, as asked; its true normal is the mesh's own, smoothed across its facets.

``normal_at`` returns the closest surface point and the true outward unit normal, for one point
(3,) or many (N, 3); it is pure numpy and cheap enough to call at 500 Hz.
"""

from __future__ import annotations

from sim.surfaces.cylinder import Cylinder
from sim.surfaces.geoms import SurfaceGeoms
from sim.surfaces.mesh import MeshSurface
from sim.surfaces.pipe import Pipe
from sim.surfaces.plane import Plane
from sim.surfaces.sphere import Sphere
from sim.surfaces.wavy_panel import WavyPanel

__all__ = [
    "Cylinder",
    "MeshSurface",
    "Pipe",
    "Plane",
    "Sphere",
    "Surface",
    "SurfaceGeoms",
    "WavyPanel",
]


Surface = Pipe | Plane | Sphere | Cylinder | WavyPanel | MeshSurface
"""Any surface the world builder accepts."""

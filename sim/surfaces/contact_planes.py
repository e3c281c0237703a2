"""The contact planes of a mesh collided as ``concave = "exact"`` (placed by ``sim.pad_contact``):
mocap bodies, each an infinite plane that collides with the pad alone."""

from __future__ import annotations

import mujoco
import numpy as np

PROXIES = 4
"""Contact planes per surface: a smooth region gives one contact, a step's inner corner two."""

PROXY_BIT = 2
"""Collision bit of the planes (``contype``): the pad's ``conaffinity`` gets it, nothing else
has it, so they collide with the pad only."""

PARK = np.array([0.0, 0.0, -100.0])
"""Where an unused plane waits [m] (facing up, 100 m below the floor: no contact)."""


def add_proxies(spec: mujoco.MjSpec, name: str) -> tuple[str, ...]:
    """:data:`PROXIES` contact planes for the surface ``name``: geoms ``name/contact<j>``."""
    names = []
    for j in range(PROXIES):
        body = spec.worldbody.add_body()
        body.name = f"{name}/contact{j}"
        body.mocap = True
        body.pos = PARK.copy()
        geom = body.add_geom()
        geom.name = f"{name}/contact{j}"
        geom.type = mujoco.mjtGeom.mjGEOM_PLANE
        geom.size = np.array([0.03, 0.03, 0.005])  # drawn size; it collides as an infinite plane
        geom.rgba = np.array([0.9, 0.2, 0.2, 0.0])
        geom.group = 3
        geom.contype = PROXY_BIT
        geom.conaffinity = 0
        geom.priority = -1  # the pad's friction, solref and solimp govern, as on other surfaces
        names.append(geom.name)
    return tuple(names)

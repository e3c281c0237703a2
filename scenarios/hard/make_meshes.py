"""Writes the hard-surface suite's meshes into ``meshes/`` beside this file (run it once; the
scenarios refuse a missing file and name it).

    python scenarios/hard/make_meshes.py

Every mesh is a closed solid in metres, its working face toward local +z (the scenarios turn
local +z toward the robot with ``rpy = [0, -pi/2, 0]``: local x up, local y to the robot's
left), made from formulas here, so no file is downloaded and a run is reproducible. The files
use every format the loader reads: STL (binary), OBJ, PLY, GLB.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent / "meshes"


def height_solid(
    height: Callable[[np.ndarray, np.ndarray], np.ndarray],
    xs: np.ndarray,
    ys: np.ndarray,
    thickness: float = 0.03,
) -> trimesh.Trimesh:
    """A closed slab: the surface z = height(x, y) on the grid xs x ys [m], a flat back at
    min(height) - thickness, and four walls, wound outward."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = height(X, Y)
    nx, ny = len(xs), len(ys)
    back = float(Z.min()) - thickness
    top = np.stack([X, Y, Z], -1).reshape(-1, 3)
    bottom = np.stack([X, Y, np.full_like(Z, back)], -1).reshape(-1, 3)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    up = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    down = up[:, ::-1] + nx * ny
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])
    nxt = np.roll(ring, -1)
    walls = np.concatenate(
        [
            np.stack([nxt, ring, ring + nx * ny], 1),
            np.stack([nxt, ring + nx * ny, nxt + nx * ny], 1),
        ]
    )
    mesh = trimesh.Trimesh(np.vstack([top, bottom]), np.concatenate([up, down, walls]))
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def saddle(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A hyperbolic paraboloid, curvature radii ±0.5 m."""
    return (x * x - y * y) / (2 * 0.5)


def bowl(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A dish 25 mm deep and 0.36 m across, smooth into the flat rim."""
    r2 = (x * x + y * y) / 0.18**2
    return -0.025 * np.where(r2 < 1.0, (1.0 - r2) ** 2, 0.0)


def dented(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A flat panel with five dents (4-8 mm deep, 3-5 cm wide)."""
    z = np.zeros_like(x)
    for cx, cy, depth, width in [
        (0.0, 0.0, 0.008, 0.05),
        (0.08, 0.1, 0.005, 0.03),
        (-0.1, -0.08, 0.006, 0.04),
        (0.12, -0.12, 0.004, 0.03),
        (-0.06, 0.14, 0.007, 0.045),
    ]:
        z -= depth * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * width**2))
    return z


def ribbed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rounded ribs 4 mm high, 10 cm wide, every 15 cm, running along local x, flat between.

    Their crests and feet curve with a radius of 0.13 m, more than the 5 cm dome pad's, so the
    pad can follow them (slopes up to 7°); a rib narrower than the pad (2 cm, 5 mm high) holds
    it up on two points at once, where no normal is the surface's."""
    phase = np.mod(y + 0.075, 0.15) - 0.075
    return 0.004 * np.where(np.abs(phase) < 0.05, np.cos(np.pi * phase / 0.1) ** 2, 0.0)


STEPS = (0.002, 0.005, 0.010)  # step heights [m], toward -y (the robot's right)
RISERS = (-0.04, -0.12, -0.20)  # where each step is [m]: a raster from y = 0 toward -y crosses all


def steps(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Treads 8 cm wide, each step down by STEPS[i] crossing y = RISERS[i]."""
    z = np.zeros_like(y)
    for y0, h in zip(RISERS, STEPS, strict=True):
        z -= np.where(y < y0, h, 0.0)
    return z


def step_ys() -> np.ndarray:
    """A grid across the steps with two rows 0.2 mm apart at each riser (walls ~89 deg)."""
    ys = list(np.linspace(-0.5, 0.5, 101))
    for y0 in RISERS:
        ys += [y0 - 1e-4, y0 + 1e-4]
    ys = sorted(set(np.round(ys, 6)) - {round(y0, 6) for y0 in RISERS})
    return np.array(ys)


def pipe(radius: float, length: float, segments: int) -> trimesh.Trimesh:
    """A closed cylinder along local x (a pipe mesh, convex)."""
    mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=segments)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0]))
    return mesh


def ellipsoid(triangles: int) -> trimesh.Trimesh:
    """A smooth convex body (semi-axes 0.3, 0.35, 0.2 m) of about ``triangles`` triangles."""
    n = max(8, int(round(math.sqrt(triangles / 4))))
    mesh = trimesh.creation.uv_sphere(radius=1.0, count=[n, n])
    mesh.vertices *= np.array([0.35, 0.3, 0.2])
    return mesh


def main() -> None:
    OUT.mkdir(exist_ok=True)
    # Panels reach 0.5 m to either side (local y): a 0.3 m raster from the middle, with the
    # base driven sideways, stays on them.
    grid = np.linspace(-0.3, 0.3, 49)
    wide = np.linspace(-0.5, 0.5, 81)
    fine = np.linspace(-0.25, 0.25, 61)
    wide_fine = np.linspace(-0.5, 0.5, 121)
    # Pipes are 2 m long, 1 m to either side: a teleoperated stretch, the base slammed along
    # them and a raster after it stay on the pipe, off its end caps.
    meshes = {
        "saddle.stl": height_solid(saddle, grid, wide),
        "bowl.obj": height_solid(bowl, fine, fine),
        "dented_panel.ply": height_solid(dented, fine, wide_fine),
        "ribbed_panel.glb": height_solid(ribbed, np.linspace(-0.25, 0.25, 26), wide_fine),
        "steps_panel.obj": height_solid(steps, np.linspace(-0.25, 0.25, 11), step_ys()),
        "pipe_r050.stl": pipe(0.05, 2.0, 512),
        "pipe_r100.ply": pipe(0.10, 2.0, 256),
        "ellipsoid_10k.stl": ellipsoid(10_000),
        "ellipsoid_50k.stl": ellipsoid(50_000),
        "panel_box.obj": trimesh.creation.box(extents=[0.6, 0.6, 0.03]),
    }
    for name, mesh in meshes.items():
        mesh.export(OUT / name)
        print(f"{name}: {len(mesh.faces)} triangles, watertight {mesh.is_watertight}")


if __name__ == "__main__":
    main()

"""Checks shared by the trajectory tests: dense sampling and swept-disc coverage, written
independently of the code under test."""

from __future__ import annotations

import math

import numpy as np

from controller.trajectory import Trajectory

DT = 1.0 / 500.0  # control period [s]


def sample_all(traj: Trajectory, dt: float = DT, extra: float = 0.1) -> tuple[np.ndarray, ...]:
    """Samples at t = k * dt from 0 to past the end.

    Returns:
        times (N,) [s], positions (N, 2) [m], velocities (N, 2) [m/s], progress (N,), done (N,).
    """
    n = math.floor((traj.duration + extra) / dt) + 1
    t = np.arange(n) * dt  # (N,)
    samples = [traj.sample(float(tk)) for tk in t]
    pos = np.array([s.position for s in samples])  # (N, 2)
    vel = np.array([s.velocity for s in samples])  # (N, 2)
    prog = np.array([s.progress for s in samples])  # (N,)
    done = np.array([s.done for s in samples])  # (N,)
    return t, pos, vel, prog, done


def points_in_polygon(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of pts (M, 2) lie inside poly (K, 2); (M,) bool."""
    x, y = pts[:, :1], pts[:, 1:]  # (M, 1)
    xi, yi = poly[:, 0], poly[:, 1]  # (K,)
    xj, yj = np.roll(xi, 1), np.roll(yi, 1)  # (K,)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = xi + (xj - xi) * (y - yi) / (yj - yi)  # (M, K)
    crosses = ((yi > y) != (yj > y)) & (x < x_cross)
    return np.count_nonzero(crosses, axis=1) % 2 == 1


def covered_fraction(poly: np.ndarray, line: np.ndarray, radius: float, cell: float) -> float:
    """Fraction of the polygon within ``radius`` of the polyline, on a grid of cell centres.

    The polyline is resampled every cell / 8 (keeping its vertices) and a disc is stamped at each
    point; the union of the discs differs from the swept band by under (cell / 8)^2 / (8 radius).

    Args:
        poly: polygon (K, 2) [m].
        line: polyline (P, 2) [m].
        radius: radius of the swept disc [m].
        cell: grid spacing [m].
    """
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    nx, ny = (int(v) for v in np.ceil((hi - lo) / cell))
    xs = lo[0] + cell * (np.arange(nx) + 0.5)  # (nx,) cell centres [m]
    ys = lo[1] + cell * (np.arange(ny) + 0.5)  # (ny,)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)  # (ny * nx, 2)
    inside = points_in_polygon(poly, grid).reshape(ny, nx)
    s_vertex = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))))
    n_dense = int(np.ceil(s_vertex[-1] / (cell / 8))) + 1
    s = np.union1d(np.linspace(0.0, s_vertex[-1], n_dense), s_vertex)  # (P',) [m]
    px, py = np.interp(s, s_vertex, line[:, 0]), np.interp(s, s_vertex, line[:, 1])  # (P',)
    ix0 = np.floor((px - lo[0]) / cell).astype(int)
    iy0 = np.floor((py - lo[1]) / cell).astype(int)
    covered = np.zeros((ny, nx), dtype=bool)
    reach = int(np.ceil(radius / cell)) + 1
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            ix, iy = ix0 + di, iy0 + dj
            ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
            cx, cy = lo[0] + (ix + 0.5) * cell, lo[1] + (iy + 0.5) * cell
            hit = ok & ((cx - px) ** 2 + (cy - py) ** 2 <= (radius + 1e-9) ** 2)
            covered[iy[hit], ix[hit]] = True
    return np.count_nonzero(covered & inside) / np.count_nonzero(inside)

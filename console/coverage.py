"""The coverage map: how much work the tool has done on each patch of the surface.

Preston's law: material removed per area ∝ pressure × sliding speed × time. With the pad's
contact area taken as constant, the removal a cell receives is ∝ ∫ F · v dt = F × the distance
slid over it, the "work" [J = N·m] this module accumulates. A sample's work (pressing force ×
sliding speed × time since the previous sample) is spread evenly over the cells under the pad's
footprint, a disc of ``footprint`` radius around the contact point, in the surface's chart
coordinates (``console.surface_coords``). The sliding speed is the commanded tangential tool
speed (the state's ``tool_twist``): the contact point's own motion also holds the pad rolling as
it aligns, which is not sliding.

Uniformity: the coefficient of variation (standard deviation / mean) of the work over the worked
patch, the cells that received at least ``patch_fraction`` of the 95th-percentile cell's work (so
the thin, half-covered rim of the path does not count as unevenness). 0 is perfectly even.

Pure: no viser, no Zenoh; ``console.coverage_view`` draws it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import NamedTuple

import numpy as np

CELL = 0.01  # grid cell side [m]
FOOTPRINT = 0.02  # radius of the pad's contact footprint [m]
CONTACT_FORCE = 2.0  # pressing force above which the pad counts as working [N]
MAX_GAP = 0.2  # samples farther apart in time are not joined by a slide [s]
PATCH_FRACTION = 0.5  # of the 95th-percentile cell's work: the worked patch
WORKING_MODES = frozenset({"teleop", "auto"})


class Uniformity(NamedTuple):
    """Attributes:
    cv: coefficient of variation of the work over the worked patch [-] (NaN: no patch).
    patch_area: area of the worked patch [m²].
    total_work: all the work deposited [J].
    cells: cells holding any work.
    """

    cv: float
    patch_area: float
    total_work: float
    cells: int


class CoverageMap:
    """Work per cell, per surface.

    Args:
        cell: grid cell side [m].
        footprint: radius of the disc a deposit is spread over [m].
    """

    def __init__(self, cell: float = CELL, footprint: float = FOOTPRINT) -> None:
        if not (cell > 0 and footprint >= 0):
            raise ValueError(f"cell = {cell}, footprint = {footprint}: need cell > 0, >= 0")
        self.cell = cell
        self.footprint = footprint
        n = int(math.ceil(footprint / cell))
        self._offsets = [
            (di, dj)
            for di in range(-n, n + 1)
            for dj in range(-n, n + 1)
            if (di * cell) ** 2 + (dj * cell) ** 2 <= footprint**2 + 1e-12
        ]
        self._work: defaultdict[tuple[int, int, int], float] = defaultdict(float)
        self.version = 0  # bumped on every change (a view redraws only when it moved)

    def __len__(self) -> int:
        return len(self._work)

    def deposit(self, surface: int, u: float, v: float, work: float) -> None:
        """Spreads ``work`` [J] evenly over the footprint around chart point (u, v) [m]."""
        if not work > 0.0:
            return
        i0, j0 = round(u / self.cell), round(v / self.cell)
        share = work / len(self._offsets)
        for di, dj in self._offsets:
            self._work[(surface, i0 + di, j0 + dj)] += share
        self.version += 1

    def reset(self) -> None:
        """Forgets all the work."""
        self._work.clear()
        self.version += 1

    def cells(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(surface index, u, v cell centres [m], work [J]) of every worked cell, each (N,)."""
        if not self._work:
            empty = np.zeros(0)
            return empty.astype(int), empty, empty, empty
        keys = np.array(list(self._work.keys()), dtype=np.int64)  # (N, 3)
        work = np.fromiter(self._work.values(), dtype=float, count=len(self._work))
        return keys[:, 0], keys[:, 1] * self.cell, keys[:, 2] * self.cell, work

    def uniformity(self, patch_fraction: float = PATCH_FRACTION) -> Uniformity:
        """The coefficient of variation over the worked patch (see the module)."""
        _, _, _, work = self.cells()
        if work.size == 0:
            return Uniformity(math.nan, 0.0, 0.0, 0)
        patch = work[work >= patch_fraction * float(np.percentile(work, 95))]
        mean = float(patch.mean())
        cv = float(patch.std() / mean) if mean > 0 else math.nan
        return Uniformity(cv, patch.size * self.cell**2, float(work.sum()), int(work.size))


class PrestonAccumulator:
    """Feeds a CoverageMap from the state stream: one call per ControllerState.

    Args:
        coverage: the map it deposits into.
        contact_force: pressing force above which the pad works [N].
    """

    def __init__(self, coverage: CoverageMap, contact_force: float = CONTACT_FORCE) -> None:
        self.coverage = coverage
        self.contact_force = contact_force
        self._last: tuple[float, int] | None = None  # stamp, surface of the last working sample

    def observe(
        self,
        stamp: float,
        surface: int | None,
        uv: tuple[float, float],
        press_force: float,
        speed: float,
        mode: str,
    ) -> float:
        """Records one sample; returns the work deposited [J].

        Args:
            stamp: the state's stamp [s] (the controller's clock).
            surface: index of the surface under the contact point (None: none).
            uv: the contact point's chart coordinates on that surface [m].
            press_force: pressing force [N].
            speed: sliding (tangential tool) speed [m/s].
            mode: the controller's mode; only teleop and auto slide under force.
        """
        working = surface is not None and mode in WORKING_MODES and press_force > self.contact_force
        last = self._last
        self._last = (stamp, surface) if working and surface is not None else None
        if not working or last is None or surface is None:
            return 0.0
        t0, s0 = last
        dt = stamp - t0
        if s0 != surface or not 0.0 < dt <= MAX_GAP:
            return 0.0
        work = press_force * abs(speed) * dt
        self.coverage.deposit(surface, uv[0], uv[1], work)
        return work

    def reset(self) -> None:
        """Forgets the previous sample (the next one starts a new slide)."""
        self._last = None

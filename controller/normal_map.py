"""A map of the surface normal the tool has felt, as a feed-forward for the alignment (8) on the
passes that follow.

The torque alignment turns the tool only once a misalignment has built up behind the torque's
low-pass, about 0.2 s: a normal that turns within a few centimetres (a rib's flank, a dent's rim,
a bowl's wall) is followed late, and the curvature feed-forward (``controller.curvature``) learns
one map A for the whole surface, which is 0 on average over ribs. What a raster's pass felt is,
a step-over away, what the next pass will meet: so each pressing, sliding tick writes the normal
the tool felt where it felt it, and the alignment turns the tool at the rate the map's normal
turns along the path ahead.

Written: the normal is the tool's axis corrected by the misalignment its torques report
(n = −z + (τ_x y − τ_y x) / (F R), tool axes x, y, z in the odometry frame; the tool's z points
into the surface). The torques come through the alignment's two-stage low-pass, so the contact
point and the axes are passed through the same filter, and the normal is written where the
filtered point says: the filter's lag cancels (as in ``controller.curvature``). A cell of
``map_cell`` keeps the mean of one visit; a visit after ``map_min_age_s`` replaces it.

Read: only cells at least ``map_min_age_s`` old (earlier passes, not the tool's own wake) and at
most ``map_memory_s``. The normal at a point is the kernel-weighted mean of the cells around it,
the kernel narrow along the path (a feature's width is kept) and wide across it (the pass a
step-over away counts). The feed-forward is the rotation between the normals at two points a
``map_span`` apart ahead of the tool, divided by the time the tool takes between them: the map's
own offsets (odometry drift, a pass that lagged) cancel in the difference; the torque term keeps
correcting what is left. Where the map has too little weight the curvature feed-forward is used
instead, and blended in between.

The map is the one part of the tracker's state that is updated in place (it only grows: a state
keeps the one map of its run); its arrays hold ``CAPACITY`` cells, the oldest overwritten.
"""

from __future__ import annotations

import math

import numpy as np

CAPACITY = 40_000
# [ticks] the feed-forward is read every this many ticks and held between (0.4 mm of sliding at
# 4 cm/s and 500 Hz); a read costs a least-squares fit over the cells around the tool.
READ_EVERY = 5
# [-] the kernel weight (sum over cells) at which the map's feed-forward replaces the curvature's
# fully: about three cells one lateral sigma away.
FULL_WEIGHT = 0.5
# [m²] the least-squares plane's ridge: a spread of the cells along the path of 4 mm (in std)
# supports the slope along it by half.
_RIDGE = 0.004**2


class NormalMap:
    """Normals felt on the surface, odometry frame, and the writer's low-pass."""

    def __init__(
        self, cell: float, radius: float, min_age: float, memory: float, pad_radius: float
    ) -> None:
        self.cell = cell
        self.pad_radius = pad_radius
        self.radius = radius
        self.min_age = min_age
        self.memory = memory
        self._index: dict[tuple[int, int, int], int] = {}
        self._keys: list[tuple[int, int, int] | None] = [None] * CAPACITY
        self._points = np.zeros((CAPACITY, 3))
        self._normals = np.zeros((CAPACITY, 3))
        self._count = np.zeros(CAPACITY)
        self._stamp = np.full(CAPACITY, -math.inf)
        self._next = 0
        self._size = 0
        self._f1: np.ndarray | None = None  # first and second low-pass stage of p, x, y, z (12)
        self._f2: np.ndarray | None = None
        self._held = (0.0, 0.0, 0.0, 0.0)  # the last feed-forward read, and ticks it is held
        self._held_for = 0

    def __len__(self) -> int:
        return self._size

    def reset_filter(self) -> None:
        """Out of contact: the next contact's filter starts from its own first sample, and the
        next feed-forward is read afresh."""
        self._f1 = self._f2 = None
        self._held_for = 0

    def feedforward_held(
        self,
        T_contact: np.ndarray,
        m_x: float,
        m_y: float,
        v_x: float,
        v_y: float,
        lead: float,
        stamp: float,
    ) -> tuple[float, float, float, float]:
        """``feedforward``, read every ``READ_EVERY`` calls and held between."""
        if self._held_for <= 0:
            self._held = self.feedforward(T_contact, m_x, m_y, v_x, v_y, lead, stamp)
            self._held_for = READ_EVERY
        self._held_for -= 1
        return self._held

    def write(
        self, T_contact: np.ndarray, m_x: float, m_y: float, a: float, stamp: float, store: bool
    ) -> None:
        """One tick of the writer: T_contact the contact frame in the odometry frame (4, 4);
        m_x, m_y the filtered torques over F R [rad]; a the torque filter's coefficient;
        store: write this tick (pressing, sliding, no edge hold) or only filter."""
        x = np.concatenate((T_contact[:3, 3], T_contact[:3, 0], T_contact[:3, 1], T_contact[:3, 2]))
        if self._f1 is None or self._f2 is None:
            self._f1, self._f2 = x.copy(), x.copy()
        f1, f2 = self._f1, self._f2
        f1 += a * (x - f1)
        f2 += a * (f1 - f2)
        if not store:
            return
        n = -f2[9:12] + m_x * f2[6:9] - m_y * f2[3:6]
        norm = float(np.linalg.norm(n))
        if norm < 1e-9:
            return
        n /= norm
        # The dome touches where its centre, R behind the tip, is R from the surface along n.
        self._store(f2[0:3] - self.pad_radius * (f2[9:12] + n), n, stamp)

    def _store(self, point: np.ndarray, normal: np.ndarray, stamp: float) -> None:
        c = self.cell
        key = (math.floor(point[0] / c), math.floor(point[1] / c), math.floor(point[2] / c))
        i = self._index.get(key)
        if i is None:
            i = self._next
            old = self._keys[i]
            if old is not None:
                del self._index[old]
            self._keys[i] = key
            self._index[key] = i
            self._next = (i + 1) % CAPACITY
            self._size = min(self._size + 1, CAPACITY)
            self._count[i] = 0.0
        elif stamp - self._stamp[i] > self.min_age:
            self._count[i] = 0.0  # a new visit replaces the old one
        k = self._count[i] + 1.0
        self._points[i] += (point - self._points[i]) if k == 1.0 else (point - self._points[i]) / k
        self._normals[i] += (
            (normal - self._normals[i]) if k == 1.0 else (normal - self._normals[i]) / k
        )
        self._count[i] = k
        self._stamp[i] = stamp

    def slope_at(
        self,
        query: np.ndarray,
        x_axis: np.ndarray,
        y_axis: np.ndarray,
        along: np.ndarray,
        stamp: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """How the map's normal changes across the tangent plane at ``query`` (3), by a weighted
        least-squares plane through the cells old enough, in the coordinates of the unit
        vectors x_axis, y_axis (the tool's), the kernel narrow along the unit vector ``along``.

        Returns (the mean normal (3), its slope G (3, 2) [1/m], the support S (2, 2), the
        kernel's total weight): G u is the change of the normal along a tangent direction u
        as far as the cells' spread sees it, S u the part of u it sees (ridge-regularized: cells
        on a line see nothing across it, and G u is then 0 across it, not a flat surface)."""
        n = self._size
        none = (np.zeros(3), np.zeros((3, 2)), np.zeros((2, 2)), 0.0)
        if n == 0:
            return none
        age = stamp - self._stamp[:n]
        d = self._points[:n] - query
        d2 = np.einsum("mi,mi->m", d, d)
        ok = (age >= self.min_age) & (age <= self.memory) & (d2 <= self.radius * self.radius)
        if not ok.any():
            return none
        d, d2, nrm = d[ok], d2[ok], self._normals[:n][ok]
        d_along = d @ along
        s_lat, s_along = self.radius / 2.0, self.cell
        w = np.exp(-0.5 * (d2 - d_along**2) / s_lat**2 - 0.5 * d_along**2 / s_along**2)
        weight = float(w.sum())
        mean = w @ nrm
        norm = float(np.linalg.norm(mean))
        if weight <= 1e-12 or norm < 1e-9:
            return none
        w /= weight
        uv = np.stack((d @ x_axis, d @ y_axis), axis=1)  # (m, 2)
        uv -= w @ uv
        c_pp = (uv * w[:, None]).T @ uv  # (2, 2)
        inv = np.linalg.inv(c_pp + _RIDGE * np.eye(2))
        return mean / norm, ((nrm * w[:, None]).T @ uv) @ inv, c_pp @ inv, weight

    def feedforward(
        self,
        T_contact: np.ndarray,
        m_x: float,
        m_y: float,
        v_x: float,
        v_y: float,
        lead: float,
        stamp: float,
    ) -> tuple[float, float, float, float]:
        """The map's feed-forward for the tool sliding at (v_x, v_y) [m/s, tool frame]:
        (φ̇_x, φ̇_y) [rad/s], the rate the map's normal turns at ahead of the tool, and (u_x, u_y)
        [m/s], the part of the velocity the map sees (the curvature's feed-forward is for the
        rest). Both scaled by the map's weight there, up to ``FULL_WEIGHT``. m_x, m_y: the
        filtered torques over F R [rad], which say where on the dome it touches."""
        speed = math.hypot(v_x, v_y)
        if speed <= 1e-6 or self._size == 0:
            return 0.0, 0.0, 0.0, 0.0
        R = T_contact[:3, :3]
        x_axis, y_axis = R[:, 0], R[:, 1]
        direction = x_axis * (v_x / speed) + y_axis * (v_y / speed)
        touch = T_contact[:3, 3] + self.pad_radius * (m_y * x_axis - m_x * y_axis)
        normal, slope, support, weight = self.slope_at(
            touch + direction * (speed * lead), x_axis, y_axis, direction, stamp
        )
        c = min(1.0, weight / FULL_WEIGHT)
        if c <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        v = np.array((v_x, v_y))
        omega = np.cross(normal, slope @ v) * c
        seen = (support @ v) * c
        return float(omega @ x_axis), float(omega @ y_axis), float(seen[0]), float(seen[1])

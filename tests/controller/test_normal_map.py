"""The normal map (``controller.normal_map``): what it writes, what it reads back, where it sees
nothing, and its parameters' checks. Fed poses by hand: no world."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from controller.alignment import AlignmentParams
from controller.errors import ParameterError
from controller.normal_map import CAPACITY, NormalMap

R_PAD = 0.05


def contact_on_cylinder(angle: float, y: float, r: float) -> np.ndarray:
    """The contact frame of a tool perpendicular to a cylinder of radius r along world y, at
    ``angle`` around it (0: on top): tool z into the surface, tool x around, tool y along."""
    n = np.array((math.sin(angle), 0.0, math.cos(angle)))  # outward normal
    T = np.eye(4)
    T[:3, 2] = -n
    T[:3, 1] = (0.0, 1.0, 0.0)
    T[:3, 0] = np.cross(T[:3, 1], T[:3, 2])
    T[:3, 3] = r * n + np.array((0.0, y, 0.0))
    return T


def new_map(**kw: float) -> NormalMap:
    args = {"cell": 0.01, "radius": 0.04, "min_age": 1.0, "memory": 300.0}
    args.update(kw)
    return NormalMap(pad_radius=R_PAD, **args)


def write_pass(m: NormalMap, r: float, y: float, t0: float, speed: float = 0.04) -> float:
    """Slides the aligned tool around the cylinder at y, from −0.6 to 0.6 rad, at ``speed``;
    returns the time at the end."""
    t, dt = t0, 0.002
    for angle in np.arange(-0.6, 0.6, speed * dt / r):
        m.write(contact_on_cylinder(angle, y, r), 0.0, 0.0, 0.05, t, store=True)
        t += dt
    return t


def test_the_map_turns_the_tool_at_the_cylinders_rate_on_the_next_pass():
    r, m = 0.1, new_map()
    t = write_pass(m, r, y=0.0, t0=0.0)
    assert len(m) > 0
    # A step-over of 3 cm along the axis, 2 s later: sliding around at 4 cm/s (tool x).
    T = contact_on_cylinder(0.1, 0.03, r)
    w_x, w_y, u_x, u_y = m.feedforward(T, 0.0, 0.0, 0.04, 0.0, 0.05, t + 2.0)
    assert 0.7 * 0.04 < u_x <= 0.04 and abs(u_y) < 1e-3  # it sees this direction, mostly
    # Around a cylinder at v the normal turns at v / r about the tool's y axis: for the part
    # of the velocity the map sees, at that part over r.
    assert abs(w_y) == pytest.approx(u_x / r, rel=0.1) and abs(w_x) < 0.02
    # Its sign: the tool turning with w_y about its y axis keeps z on −n ahead (tool x is
    # world −x here, towards a smaller angle).
    ahead = contact_on_cylinder(0.1 - 0.001 / r, 0.03, r)
    z_turned = T[:3, 2] + (0.001 / 0.04) * w_y * np.cross(T[:3, 1], T[:3, 2])
    assert np.dot(z_turned, ahead[:3, 2]) > np.dot(T[:3, 2], ahead[:3, 2])


def test_cells_on_a_line_see_nothing_across_it():
    """A pass along the cylinder (its axis): sliding around it, the map has no slope to give,
    and says so (the curvature's feed-forward is left that part), rather than a flat surface."""
    r, m, t = 0.1, new_map(), 0.0
    for y in np.arange(-0.2, 0.2, 0.04 * 0.002):
        m.write(contact_on_cylinder(0.0, float(y), r), 0.0, 0.0, 0.05, t, store=True)
        t += 0.002
    T = contact_on_cylinder(0.0, 0.0, r)
    w_x, w_y, u_x, u_y = m.feedforward(T, 0.0, 0.0, 0.04, 0.0, 0.05, t + 2.0)
    assert abs(u_x) < 0.004 and abs(w_y) < 0.04  # across: unseen
    w_x, w_y, u_x, u_y = m.feedforward(T, 0.0, 0.0, 0.0, 0.04, 0.05, t + 2.0)
    assert 0.7 * 0.04 < u_y <= 0.04 and abs(w_x) < 0.02 and abs(w_y) < 0.02


def test_only_cells_old_enough_and_young_enough_are_read():
    r, m = 0.1, new_map(min_age=1.0, memory=10.0)
    t = write_pass(m, r, y=0.0, t0=0.0)
    T = contact_on_cylinder(0.55, 0.01, r)  # where the pass ended: its wake, under 1 s old
    assert m.feedforward(T, 0.0, 0.0, -0.04, 0.0, 0.05, t + 0.1) == (0.0, 0.0, 0.0, 0.0)
    assert (
        m.feedforward(T, 0.0, 0.0, -0.04, 0.0, 0.05, t + 2.0)[2] < -0.5 * 0.04
    )  # at the end of the data: seen in part
    assert m.feedforward(T, 0.0, 0.0, 0.04, 0.0, 0.05, t + 60.0) == (0.0, 0.0, 0.0, 0.0)


def test_the_felt_normal_is_written_where_the_dome_touches():
    """A tool tilted by θ on a plane feels τ = F R θ: the map holds the plane's normal, at the
    point the dome touches (R θ beside the tip), not the tool's axis at the tip."""
    m, theta, a = new_map(), 0.1, 1.0  # a = 1: the filter passes everything at once
    T = np.eye(4)
    T[:3, :3] = [
        [1.0, 0.0, 0.0],
        [0.0, math.cos(theta), -math.sin(theta)],
        [0.0, math.sin(theta), math.cos(theta)],
    ]
    T[:3, :3] = T[:3, :3] @ np.diag((1.0, -1.0, -1.0))  # z into the plane z = 0, then tilted
    T[:3, 3] = (0.0, 0.0, 0.0)
    # The torque's misalignment is the plane's normal (0, 0, 1) in the tool's axes, x and y.
    n_tool = T[:3, :3].T @ np.array((0.0, 0.0, 1.0))
    m_x, m_y = n_tool[1], -n_tool[0]
    m.write(T, m_x, m_y, a, 0.0, store=True)
    (i,) = m._index.values()
    assert m._normals[i] == pytest.approx((0.0, 0.0, 1.0), abs=2e-3)
    centre = T[:3, 3] - R_PAD * T[:3, 2]
    assert m._points[i] == pytest.approx(centre - R_PAD * np.array((0.0, 0.0, 1.0)), abs=1e-3)


def test_a_full_map_overwrites_its_oldest_cells():
    m = new_map(cell=0.001)
    T = np.eye(4)
    for k in range(CAPACITY + 10):
        T[0, 3] = k * 0.001 + 0.0005
        m._store(T[:3, 3] - 0.0, np.array((0.0, 0.0, 1.0)), float(k))
    assert len(m) == CAPACITY and len(m._index) == CAPACITY
    assert (0, 0, 0) not in m._index and (CAPACITY + 9, 0, 0) in m._index


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("normal_map", 1, "true or false"),
        ("map_cell", 0.0, "[0.001, 0.1]"),
        ("map_radius", 0.005, "[map_cell = 0.01, 0.5]"),
        ("map_min_age_s", -1.0, "[0, 60]"),
        ("map_memory_s", 0.5, "(map_min_age_s = 1.0, 86400]"),
        ("map_lead_s", math.nan, "[0, 2]"),
    ],
)
def test_map_parameters_are_validated_with_their_range(field, value, allowed):
    with pytest.raises(ParameterError, match=rf"alignment\.{field} = .*{re.escape(allowed)}"):
        AlignmentParams(**{field: value})

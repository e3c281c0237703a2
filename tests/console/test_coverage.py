"""The coverage map: Preston work (force × distance slid) per surface cell, and its uniformity."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from console import surface_coords
from console.coverage import CoverageMap, PrestonAccumulator
from console.surfaces import parse_scenario

ROOT = Path(__file__).resolve().parents[2]


def _pipe():
    shapes, _ = parse_scenario((ROOT / "scenarios" / "pipe_brushing.toml").read_text())
    return shapes[0]


def test_a_deposit_is_spread_evenly_over_the_footprint_and_keeps_its_total():
    cov = CoverageMap(cell=0.01, footprint=0.02)
    cov.deposit(0, 0.10, -0.05, 2.6)
    _, u, v, work = cov.cells()
    assert len(cov) == 13  # cells whose centre is within 2 cm: 1 + 4 + 4 + 4
    assert work.sum() == pytest.approx(2.6)
    assert np.allclose(work, 2.6 / 13)
    assert np.hypot(u - 0.10, v + 0.05).max() <= 0.02 + 1e-9


def test_work_is_force_times_sliding_speed_times_time_in_working_modes_only():
    cov = CoverageMap()
    acc = PrestonAccumulator(cov)
    assert acc.observe(0.00, 0, (0.0, 0.0), 25.0, 0.05, "teleop") == 0.0  # first: no interval
    work = acc.observe(0.02, 0, (0.001, 0.0), 25.0, 0.05, "teleop")
    assert work == pytest.approx(25.0 * 0.05 * 0.02)
    # Retracting, or too light a touch: nothing.
    assert acc.observe(0.04, 0, (0.002, 0.0), 25.0, 0.05, "retract") == 0.0
    assert acc.observe(0.06, 0, (0.003, 0.0), 1.0, 0.05, "teleop") == 0.0
    assert cov.uniformity().total_work == pytest.approx(0.025)


def test_dwell_without_sliding_adds_no_work_and_gaps_are_not_slides():
    cov = CoverageMap()
    acc = PrestonAccumulator(cov)
    acc.observe(0.0, 0, (0.0, 0.0), 25.0, 0.05, "auto")
    assert acc.observe(1.0, 0, (0.0, 0.0), 25.0, 0.05, "auto") == 0.0  # 1 s apart: a gap
    assert acc.observe(1.02, 0, (0.0, 0.0), 25.0, 0.0, "auto") == 0.0  # pressing, not moving
    assert acc.observe(1.04, 1, (0.0, 0.0), 25.0, 0.05, "auto") == 0.0  # another surface
    assert len(cov) == 0


def test_an_even_raster_is_more_uniform_than_an_uneven_or_too_sparse_one():
    def raster(force_of_pass, step_over=0.02):
        cov = CoverageMap(cell=0.01, footprint=0.02)
        for k, force in enumerate(force_of_pass):
            for i in range(200):  # 0.2 m passes, 1 mm per sample
                cov.deposit(0, -0.1 + i * 0.001, k * step_over, force * 0.001)
        return cov.uniformity()

    even = raster([25.0] * 6)
    uneven = raster([25.0, 5.0] * 3)  # every other pass pressed lightly
    sparse = raster([25.0] * 6, step_over=0.04)  # step-over twice the footprint radius
    assert even.cv < 0.15
    assert uneven.cv > 0.2 and sparse.cv > 0.2
    assert 0.015 < even.patch_area < 0.03  # ~0.2 m x 0.1 m
    assert even.total_work == pytest.approx(6 * 25.0 * 0.2)


def test_reset_forgets_the_work():
    cov = CoverageMap()
    cov.deposit(0, 0.0, 0.0, 1.0)
    version = cov.version
    cov.reset()
    assert len(cov) == 0 and cov.version > version
    assert math.isnan(cov.uniformity().cv)


def test_pipe_chart_is_axial_and_arc_length_and_inverts():
    pipe = _pipe()
    u, v = np.array([0.3, -0.2]), np.array([0.0, 0.25 * math.pi / 2])
    p = surface_coords.point(pipe, u, v)
    # The pipe's axis is along world y; v = 0 faces the robot (world -x), v = r·π/2 is the top.
    assert np.allclose(p[0], [1.07 - 0.25, 0.3, 0.95])
    assert np.allclose(p[1], [1.07, -0.2, 0.95 + 0.25])
    u2, v2, d = surface_coords.chart(pipe, p + 0.01 * surface_coords.normal(pipe, u, v))
    assert np.allclose(u2, u) and np.allclose(v2, v) and np.allclose(d, 0.01)
    found = surface_coords.locate([pipe], p[0])
    assert found is not None and found.shape is pipe
    assert surface_coords.locate([pipe], np.array([0.0, 0.0, 0.0])) is None


def _dome():
    shapes, _ = parse_scenario((ROOT / "scenarios" / "dome.toml").read_text())
    return shapes[0]


def _cylinder():
    text = """
[[world.surfaces]]
kind = "cylinder"
pos = [1.2, 0.0, 0.6]
radius = 0.3
length = 1.0
"""
    shapes, notes = parse_scenario(text)
    assert notes == []
    return shapes[0]


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_two_deposits_2_mm_apart_facing_the_robot_are_2_mm_apart_in_the_chart(kind):
    """The side facing the robot (local -x) is where the work is: no seam there."""
    shape = _dome() if kind == "sphere" else _cylinder()
    r = shape.params["radius"]
    front = shape.position + np.array([-r, 0.0, 0.0])  # the point nearest the robot (world -x)
    a, b = front + [0.0, -0.001, 0.0], front + [0.0, 0.001, 0.0]
    u, v, _ = surface_coords.chart(shape, np.stack([a, b]))
    assert math.hypot(u[1] - u[0], v[1] - v[0]) == pytest.approx(0.002, rel=0.01)
    assert abs(u[0]) < 0.01 or abs(v[0]) < 0.01  # the chart's origin faces the robot


def test_sphere_chart_keeps_distances_along_parallels_and_inverts():
    dome = _dome()
    r = dome.params["radius"]
    lat = math.radians(60.0)
    # Two points 2 mm apart along the parallel at 60° latitude, on the robot's side.
    lon = np.array([-0.001, 0.001]) / (r * math.cos(lat))
    local = r * np.stack(
        [-np.cos(lat) * np.cos(lon), -np.cos(lat) * np.sin(lon), np.full(2, np.sin(lat))], axis=1
    )
    u, v, d = surface_coords.chart(dome, local @ dome.rotation.T + dome.position)
    assert u[1] - u[0] == pytest.approx(0.002, rel=1e-3) and np.allclose(v, r * lat)
    assert np.allclose(d, 0.0, atol=1e-12)
    # Round trip over the hemisphere facing the robot and beyond it.
    uu, vv = np.meshgrid(np.linspace(-0.5, 0.5, 7), np.linspace(-0.5, 0.5, 7))
    uu, vv = uu.ravel() * math.cos(0.5), vv.ravel()  # inside |lon| < 0.5 rad·r cos(lat)
    p = surface_coords.point(dome, uu * r, vv * r)
    n = surface_coords.normal(dome, uu * r, vv * r)
    assert np.allclose(np.linalg.norm(p - dome.position, axis=1), r)
    assert np.allclose(n, (p - dome.position) / r)
    u2, v2, _ = surface_coords.chart(dome, p)
    assert np.allclose(u2, uu * r) and np.allclose(v2, vv * r)


def test_cylinder_chart_inverts_on_its_front():
    cyl = _cylinder()
    u, v = np.array([0.1, -0.2, 0.0]), np.array([0.0, 0.2, -0.4])
    p = surface_coords.point(cyl, u, v)
    assert np.allclose(p[0], [1.2 - 0.3, 0.0, 0.7])  # v = 0 faces the robot
    u2, v2, d = surface_coords.chart(cyl, p + 0.01 * surface_coords.normal(cyl, u, v))
    assert np.allclose(u2, u) and np.allclose(v2, v) and np.allclose(d, 0.01)

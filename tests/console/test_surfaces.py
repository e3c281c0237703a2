"""The shipped scenarios' surfaces as the console draws them (console.surfaces, no sim import)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from console import surfaces
from console.surfaces import parse_scenario
from transport.wire.surface_schema import rpy_matrix

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


def _shapes(name: str) -> list[surfaces.Shape]:
    shapes, notes = parse_scenario((ROOT / "scenarios" / name).read_text())
    assert notes == []
    return shapes


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_rpy_is_fixed_axis_xyz() -> None:
    assert np.allclose(rpy_matrix([0, -math.pi / 2, 0]) @ [0, 0, 1], [-1, 0, 0])
    assert np.allclose(rpy_matrix([0, -math.pi / 2, 0]) @ [1, 0, 0], [0, 0, 1])
    assert np.allclose(rpy_matrix([0, 0, math.pi / 2]) @ [1, 0, 0], [0, 1, 0])
    r, p, y = 0.3, -0.7, 1.1
    Rx = rpy_matrix([r, 0, 0])
    Ry = rpy_matrix([0, p, 0])
    Rz = rpy_matrix([0, 0, y])
    assert np.allclose(rpy_matrix([r, p, y]), Rz @ Ry @ Rx)
    assert np.allclose(Rx @ [0, 0, 1], [0, -math.sin(r), math.cos(r)])


@pytest.mark.parametrize("rpy", [(0, 0, 0), (0.3, -0.7, 1.1), (math.pi, 0, 0), (0, 0, math.pi)])
def test_quaternion_matches_the_matrix(rpy: tuple[float, float, float]) -> None:
    R = rpy_matrix(rpy)
    assert np.allclose(_quat_matrix(surfaces.matrix_wxyz(R)), R)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_parses_into_meshes(path: Path) -> None:
    shapes, notes = parse_scenario(path.read_text())
    assert shapes and notes == []
    for s in shapes:
        assert s.vertices.ndim == 2 and s.vertices.shape[1] == 3
        assert s.faces.dtype == np.uint32 and s.faces.max() < len(s.vertices)
        assert np.all(np.isfinite(s.world_vertices()))


def test_pipe_brushing_pipe_lies_along_world_y_centred_on_its_axis() -> None:
    (pipe,) = _shapes("pipe_brushing.toml")
    assert pipe.kind == "pipe"
    assert np.allclose(pipe.position, [1.07, 0.0, 0.95])
    axis = pipe.rotation[:, 0]  # the pipe's local x
    assert np.allclose(axis, [0, 1, 0])
    v = pipe.world_vertices()
    along = (v - pipe.position) @ axis
    radial = np.linalg.norm((v - pipe.position) - np.outer(along, axis), axis=1)
    assert along.min() == pytest.approx(-1.5, abs=1e-6) and along.max() == pytest.approx(1.5)
    rim = radial > 1e-6  # all but the two cap centres
    assert np.allclose(radial[rim], 0.25, atol=1e-6)
    # the front of the pipe (toward the robot) is at x = 1.07 - 0.25 = 0.82 m
    assert v[:, 0].min() == pytest.approx(0.82, abs=1e-6)


def test_flat_panel_face_points_at_the_robot() -> None:
    (plane,) = _shapes("flat_panel.toml")
    assert plane.kind == "plane"
    assert np.allclose(plane.rotation[:, 2], [-1, 0, 0])  # face normal toward the robot
    assert np.allclose(plane.rotation[:, 0], [0, 0, 1])  # local x up
    v = plane.world_vertices()
    assert v[:, 0].min() == pytest.approx(0.82) and v[:, 0].max() == pytest.approx(0.84)
    assert v[:, 2].min() == pytest.approx(0.45) and v[:, 2].max() == pytest.approx(1.45)
    assert v[:, 1].min() == pytest.approx(-0.6) and v[:, 1].max() == pytest.approx(0.6)


def test_dome_sphere() -> None:
    (sphere,) = _shapes("dome.toml")
    assert sphere.kind == "sphere" and np.allclose(sphere.position, [1.22, 0.0, 0.95])
    r = np.linalg.norm(sphere.world_vertices() - sphere.position, axis=1)
    assert np.allclose(r, 0.4, atol=1e-6)


def test_wavy_panel_follows_the_formula() -> None:
    (wavy,) = _shapes("wavy_panel.toml")
    assert wavy.kind == "wavy_panel"
    assert wavy.params == {"size": [0.8, 1.0], "amplitude": 0.01, "wavelength": 0.3}
    x, y, h = wavy.vertices[:, 0], wavy.vertices[:, 1], wavy.vertices[:, 2]
    k = 2 * math.pi / 0.3
    assert np.allclose(h, 0.01 * np.sin(k * x) * np.cos(k * y), atol=1e-6)
    assert h.max() == pytest.approx(0.01, abs=5e-4)
    v = wavy.world_vertices()  # wave height along world -x about the mean plane x = 0.82
    assert v[:, 0].min() == pytest.approx(0.81, abs=5e-4)
    assert v[:, 0].max() == pytest.approx(0.83, abs=5e-4)
    assert v[:, 2].min() == pytest.approx(0.55) and v[:, 2].max() == pytest.approx(1.35)


def test_cylinder_defaults_mesh_and_bad_entries() -> None:
    text = """
[[world.surfaces]]
kind = "cylinder"
pos = [1.0, 0.5, 0.4]
rpy = [1.5707963267948966, 0.0, 0.0]
radius = 0.1
length = 0.8

[[world.surfaces]]
kind = "pipe"
pos = [0.0, 0.0, 1.0]

[[world.surfaces]]
kind = "mesh"
path = "part.stl"
pos = [0.0, 0.0, 0.0]

[[world.surfaces]]
kind = "sphere"
pos = [0.0, 0.0]
radius = 1.0

[[world.surfaces]]
kind = "cube"
pos = [0.0, 0.0, 0.0]
"""
    shapes, notes = parse_scenario(text)
    cyl, pipe = shapes
    assert np.allclose(cyl.rotation[:, 2], [0, -1, 0])  # local z turned by roll +90°
    along = (cyl.world_vertices() - cyl.position) @ cyl.rotation[:, 2]
    assert along.min() == pytest.approx(-0.4) and along.max() == pytest.approx(0.4)
    assert pipe.params == {"radius": 0.25, "length": 3.0} and np.allclose(pipe.rotation, np.eye(3))
    assert len(notes) == 3
    assert "mesh" in notes[0] and "part.stl" in notes[0]
    assert "surfaces[3]" in notes[1] and "pos" in notes[1]
    assert "cube" in notes[2]
    assert parse_scenario("not [ toml")[0] == []

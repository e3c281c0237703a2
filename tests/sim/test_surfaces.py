"""Surface descriptions: validation, mesh reading, convexity and true normals (no stepping)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from sim.errors import SimError, SurfaceError
from sim.surfaces import Cylinder, MeshSurface, Pipe, Plane, Sphere, WavyPanel

RNG = np.random.default_rng(7)


def rot(rpy: tuple[float, float, float]) -> np.ndarray:
    """Fixed-axis XYZ: Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


# ---------------------------------------------------------------------------- mesh files

BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
BOX_QUADS = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def box_triangles(half: tuple[float, float, float]) -> np.ndarray:
    """Triangles (12, 3, 3) of an axis-aligned box centred at the origin, outward winding."""
    v = BOX_CORNERS * np.array(half)
    tris = []
    for a, b, c, d in BOX_QUADS:
        tris += [(v[a], v[b], v[c]), (v[a], v[c], v[d])]
    return np.array(tris)


def write_stl(path: Path, tris: np.ndarray, binary: bool) -> Path:
    if binary:
        out = bytearray(b"omnisurf test".ljust(80, b" ") + struct.pack("<I", len(tris)))
        for t in tris:
            out += struct.pack("<12fH", 0, 0, 0, *t.ravel(), 0)
        path.write_bytes(bytes(out))
    else:
        lines = ["solid box"]
        for t in tris:
            lines += ["facet normal 0 0 0", " outer loop"]
            lines += [f"  vertex {x:.9g} {y:.9g} {z:.9g}" for x, y, z in t]
            lines += [" endloop", "endfacet"]
        path.write_text("\n".join([*lines, "endsolid box", ""]))
    return path


def write_l_obj(path: Path) -> Path:
    """An L-shaped prism (a step seen from above): x in [0, 2], y in [0, 1].

    Its profile in the xz plane: 0.4 m high for x < 1, 1.0 m high for x > 1. Quads and negative
    indices exercise the OBJ reader.
    """
    profile = [(0, 0), (2, 0), (2, 1.0), (1, 1.0), (1, 0.4), (0, 0.4)]
    lines = [f"v {x} 0 {z}" for x, z in profile] + [f"v {x} 1 {z}" for x, z in profile]
    n = len(profile)
    # caps (the concave hexagon as a fan from the reflex corner 4 is valid)
    lines.append("f 5 6 1 2 3 4")
    lines.append("f 11 10 9 8 7 12")
    for i in range(n):
        j = (i + 1) % n
        lines.append(f"f {i + 1} {i + 1 + n} {j + 1 + n} {j + 1}")
    lines[-1] = "f -7 -1 -6 -12"  # the last side quad (6 12 7 1) written with negative indices
    path.write_text("# L prism\n" + "\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("make", "field", "value"),
    [
        (lambda: Pipe(pos=(0, 1, 0.9), radius=-0.25), "Pipe.radius", "-0.25"),
        (lambda: Pipe(pos=(0, 1, 0.9), length=0), "Pipe.length", "0"),
        (lambda: Pipe(pos=(0, 1, 0.1)), "Pipe.pos", "0.1"),
        (lambda: Pipe(pos=(0, 1, 0.9), rpy=(0, 1.2, 0)), "Pipe.rpy", "1.2"),
        (lambda: Plane(pos=(0, 0, 1), size=(1.0, 0.0)), "Plane.size", "0.0"),
        (lambda: Plane(pos=(0, 0)), "Plane.pos", "(0, 0)"),
        (lambda: Sphere(pos=(0, 0, 0), radius=float("nan")), "Sphere.radius", "nan"),
        (lambda: Cylinder(pos=(0, 0, 0), radius=0.1, length=-1), "Cylinder.length", "-1"),
        (lambda: WavyPanel(pos=(0, 0, 0), resolution=0.1), "WavyPanel.resolution", "0.1"),
        (lambda: WavyPanel(pos=(0, 0, 0), amplitude=0), "WavyPanel.amplitude", "0"),
        (lambda: MeshSurface(path="nope.stl", pos=(0, 0, 0)), "MeshSurface.path", "nope.stl"),
        (lambda: MeshSurface(path="a.ply", pos=(0, 0, 0)), "MeshSurface.path", "a.ply"),
    ],
)
def test_bad_fields_are_named(make, field: str, value: str) -> None:
    with pytest.raises(SurfaceError) as info:
        make()
    assert isinstance(info.value, ValueError) and isinstance(info.value, SimError)
    message = str(info.value)
    assert field in message and value in message and "must" in message


def test_bad_concave_option(tmp_path: Path) -> None:
    path = write_stl(tmp_path / "box.stl", box_triangles((0.1, 0.1, 0.1)), binary=False)
    with pytest.raises(SurfaceError, match=r"MeshSurface\.concave = 'maybe'.*heightfield"):
        MeshSurface(path=path, pos=(0, 0, 0), concave="maybe")  # type: ignore[arg-type]


def test_surfaces_are_frozen_and_hashable() -> None:
    pipe = Pipe(pos=(0, 1, 0.9))
    with pytest.raises(AttributeError):
        pipe.radius = 1.0  # type: ignore[misc]
    assert pipe == Pipe(pos=(0.0, 1.0, 0.9)) and hash(pipe) == hash(Pipe(pos=(0, 1, 0.9)))
    assert pipe.axis_height == 0.9


# ---------------------------------------------------------------------------- primitives


def test_pipe_normal_is_radial() -> None:
    rpy = (0.0, 0.1, 0.6)
    pipe = Pipe(pos=(0.5, 1.0, 0.9), rpy=rpy)
    R = rot(rpy)
    station = RNG.uniform(-1.4, 1.4, 50)
    angle = RNG.uniform(-np.pi, np.pi, 50)
    offset = RNG.uniform(-0.2, 0.3, 50)  # inside and outside the wall
    radial_local = np.column_stack([np.zeros(50), np.cos(angle), np.sin(angle)])
    radial = radial_local @ R.T
    on_axis = np.array(pipe.pos) + station[:, None] * R[:, 0]
    points = on_axis + (pipe.radius + offset)[:, None] * radial
    closest, normal = pipe.normal_at(points)
    np.testing.assert_allclose(normal, radial, atol=1e-12)
    np.testing.assert_allclose(closest, on_axis + pipe.radius * radial, atol=1e-12)
    # one point in, one point out, same answer
    c1, n1 = pipe.normal_at(points[3])
    assert c1.shape == (3,) and n1.shape == (3,)
    np.testing.assert_allclose(n1, normal[3])


def test_cylinder_barrel_cap_and_rim() -> None:
    rpy = (0.3, -0.2, 1.0)
    cyl = Cylinder(pos=(1.0, 0.0, 0.5), radius=0.2, length=0.6, rpy=rpy)
    R = rot(rpy)
    local = np.array([[0.25, 0.0, 0.1], [0.05, 0.02, 0.35], [0.0, 0.0, -0.29], [0.3, 0.0, 0.4]])
    closest, normal = cyl.normal_at(local @ R.T + cyl.pos)
    expect_n = np.array([[1, 0, 0], [0, 0, 1], [0, 0, -1], [0.1, 0, 0.1] / np.hypot(0.1, 0.1)])
    expect_c = np.array([[0.2, 0.0, 0.1], [0.05, 0.02, 0.3], [0.0, 0.0, -0.3], [0.2, 0.0, 0.3]])
    np.testing.assert_allclose(normal, expect_n @ R.T, atol=1e-12)
    np.testing.assert_allclose(closest, expect_c @ R.T + cyl.pos, atol=1e-12)


def test_plane_normal_is_face_normal() -> None:
    rpy = (np.pi / 2, 0.0, 0.4)  # a wall
    plane = Plane(pos=(1.0, 0.2, 0.8), size=(0.6, 0.4), rpy=rpy)
    R = rot(rpy)
    np.testing.assert_allclose(plane.face_normal, R[:, 2], atol=1e-12)
    local = np.array([[0.1, -0.1, 0.03], [0.2, 0.15, -0.01], [0.5, 0.0, 0.02]])
    closest, normal = plane.normal_at(local @ R.T + plane.pos)
    np.testing.assert_allclose(normal, np.tile(R[:, 2], (3, 1)), atol=1e-12)
    expect = np.array([[0.1, -0.1, 0.0], [0.2, 0.15, 0.0], [0.3, 0.0, 0.0]])  # clamped to edge
    np.testing.assert_allclose(closest, expect @ R.T + plane.pos, atol=1e-12)


def test_sphere_normal_is_radial() -> None:
    dome = Sphere(pos=(1.5, 0.0, -0.3), radius=0.8)
    u = RNG.normal(size=(40, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    points = np.array(dome.pos) + RNG.uniform(0.1, 1.5, (40, 1)) * u
    closest, normal = dome.normal_at(points)
    np.testing.assert_allclose(normal, u, atol=1e-12)
    np.testing.assert_allclose(closest, np.array(dome.pos) + 0.8 * u, atol=1e-12)


def test_wavy_panel_normal_follows_gradient() -> None:
    rpy = (0.2, 0.0, 0.5)
    wave = WavyPanel(pos=(1.0, 0.0, 0.7), amplitude=0.02, wavelength=0.3, rpy=rpy)
    R = rot(rpy)
    xy = RNG.uniform(-0.4, 0.4, (30, 2))
    k = 2 * np.pi / 0.3
    h = 0.02 * np.sin(k * xy[:, 0]) * np.cos(k * xy[:, 1])
    surface_local = np.column_stack([xy, h])
    gx = 0.02 * k * np.cos(k * xy[:, 0]) * np.cos(k * xy[:, 1])
    gy = -0.02 * k * np.sin(k * xy[:, 0]) * np.sin(k * xy[:, 1])
    n_local = np.column_stack([-gx, -gy, np.ones(30)])
    n_local /= np.linalg.norm(n_local, axis=1, keepdims=True)
    on_surface = surface_local @ R.T + wave.pos
    closest, normal = wave.normal_at(on_surface)
    np.testing.assert_allclose(closest, on_surface, atol=1e-9)
    np.testing.assert_allclose(normal, n_local @ R.T, atol=1e-9)
    # 5 mm off the surface along the normal: the same closest point, to within the curvature
    above = on_surface + 0.005 * (n_local @ R.T)
    closest, normal = wave.normal_at(above)
    np.testing.assert_allclose(closest, on_surface, atol=2e-4)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0)
    # a crest: x = wavelength / 4, y = 0 -> flat, normal = local +z
    _, n = wave.normal_at(np.array([0.075, 0.0, 0.05]) @ R.T + wave.pos)
    np.testing.assert_allclose(n, R[:, 2], atol=1e-12)


# ---------------------------------------------------------------------------- meshes


@pytest.mark.parametrize("binary", [False, True])
def test_convex_stl_box_normals(tmp_path: Path, binary: bool) -> None:
    path = write_stl(tmp_path / "box.stl", box_triangles((0.2, 0.3, 0.1)), binary)
    rpy = (0.0, 0.0, 0.3)
    box = MeshSurface(path=path, pos=(1.0, 0.0, 0.5), scale=2.0, rpy=rpy)
    assert box.is_convex
    assert box.vertices_world.shape == (8, 3)
    R = rot(rpy)
    local = np.array([[0.1, 0.1, 0.3], [0.5, 0.0, 0.0], [0.0, -0.55, 0.05], [0.0, 0.0, -0.15]])
    closest, normal = box.normal_at(local @ R.T + box.pos)
    expect_n = np.array([[0, 0, 1], [1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    expect_c = np.array([[0.1, 0.1, 0.2], [0.4, 0.0, 0.0], [0.0, -0.6, 0.05], [0, 0, -0.2]])
    np.testing.assert_allclose(normal, expect_n @ R.T, atol=1e-6)
    np.testing.assert_allclose(closest, expect_c @ R.T + box.pos, atol=1e-6)


def test_concave_mesh_is_refused(tmp_path: Path) -> None:
    path = write_l_obj(tmp_path / "step.obj")
    with pytest.raises(SurfaceError) as info:
        MeshSurface(path=path, pos=(0, 0, 0), concave="refuse")
    message = str(info.value)
    assert "not convex" in message and "convex hull" in message
    assert 'concave="heightfield"' in message and "convex parts" in message


def test_concave_mesh_as_heightfield(tmp_path: Path) -> None:
    path = write_l_obj(tmp_path / "step.obj")
    step = MeshSurface(path=path, pos=(1.0, 0.5, 0.0), scale=0.5, concave="heightfield")
    assert not step.is_convex
    points = np.array([[1.2, 0.75, 0.5], [1.8, 0.75, 0.9]])  # over the low and the high tread
    closest, normal = step.normal_at(points)
    np.testing.assert_allclose(closest[:, 2], [0.2, 0.5], atol=1e-9)
    np.testing.assert_allclose(normal, [[0, 0, 1], [0, 0, 1]], atol=1e-9)


def test_open_sheet_is_refused_even_if_one_sided(tmp_path: Path) -> None:
    """A paraboloid cup lies on one side of each face plane, yet its hull is a solid."""
    n = 9
    xs = np.linspace(-1.0, 1.0, n)
    lines = [f"v {x} {y} {0.3 * (x * x + y * y)}" for x in xs for y in xs]
    lines += [
        f"f {i * n + j + 1} {(i + 1) * n + j + 1} {(i + 1) * n + j + 2} {i * n + j + 2}"
        for i in range(n - 1)
        for j in range(n - 1)
    ]
    path = tmp_path / "cup.obj"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(SurfaceError, match="open surface.*convex hull"):
        MeshSurface(path=path, pos=(0, 0, 0), concave="refuse")
    cup = MeshSurface(path=path, pos=(0, 0, 0), concave="heightfield", resolution=0.01)
    closest, normal = cup.normal_at(np.array([0.0, 0.0, 0.1]))
    # the facets near the bottom slope by ~0.075: the closest point is a few mm aside, and the
    # normal there points back at the query point
    np.testing.assert_allclose(closest, 0.0, atol=0.01)
    away = np.array([0.0, 0.0, 0.1]) - closest
    np.testing.assert_allclose(normal, away / np.linalg.norm(away), atol=2e-3)


def test_stl_reader_rejects_garbage(tmp_path: Path) -> None:
    path = tmp_path / "junk.stl"
    path.write_bytes(b"\x00\x01not an stl")
    with pytest.raises(SurfaceError, match="neither an ASCII nor a binary STL"):
        MeshSurface(path=path, pos=(0, 0, 0))


def test_flat_mesh_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "sheet.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    with pytest.raises(SurfaceError, match="no volume"):
        MeshSurface(path=path, pos=(0, 0, 0))

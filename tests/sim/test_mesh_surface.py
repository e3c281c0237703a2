"""Mesh surfaces: every file format, bounds and hostile files, the smooth true normal, the convex
decomposition of a concave mesh (it collides, the pad slides across its pieces without losing
contact) and its cache."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from sim.errors import SurfaceError
from sim.surfaces import MeshSurface, decomposition, mesh_io
from sim.surfaces.decomposition_cache import CACHE_DIR, cache_key
from sim.surfaces.triangle_search import (
    LEAF,
    TriangleIndex,
    _box_d2,
    _closest_pairwise,
    _slab_d2,
)
from sim.world import ARM_HOME, build_world


def trough(path: Path) -> Path:
    """A closed slab 0.3 m square whose top is a valley, z = 0.01 (y / 0.15)^2 (concave across
    y), 2 cm thick; 204 triangles."""
    xs, ys = np.linspace(-0.15, 0.15, 4), np.linspace(-0.15, 0.15, 13)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    top = np.stack([X, Y, 0.01 * (Y / 0.15) ** 2], -1).reshape(-1, 3)
    bottom = np.stack([X, Y, np.full_like(X, -0.02)], -1).reshape(-1, 3)
    nx, ny = X.shape
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    up = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])
    nxt = np.roll(ring, -1)
    n = nx * ny
    walls = np.concatenate(
        [np.stack([nxt, ring, ring + n], 1), np.stack([nxt, ring + n, nxt + n], 1)]
    )
    mesh = trimesh.Trimesh(np.vstack([top, bottom]), np.concatenate([up, up[:, ::-1] + n, walls]))
    if mesh.volume < 0:
        mesh.invert()
    mesh.export(path)
    return path


@pytest.fixture(scope="module")
def trough_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The trough's file, decomposed once for the module (its cache beside it)."""
    path = trough(tmp_path_factory.mktemp("trough") / "trough.stl")
    MeshSurface(path=path, pos=(0, 0, 0), concave="decompose")
    return path


# ---------------------------------------------------------------------------- formats


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply", ".glb", ".gltf"])
def test_each_format_loads_as_the_same_convex_box(tmp_path: Path, suffix: str) -> None:
    box = trimesh.creation.box(extents=[0.2, 0.4, 0.1])
    path = tmp_path / f"box{suffix}"
    if suffix == ".gltf":
        path.write_bytes(box.export(file_type="gltf", embed_buffers=True)["model.gltf"])
    else:
        box.export(path)
    surface = MeshSurface(path=path, pos=(1.0, 0.0, 0.5))
    assert surface.is_convex and surface.collision_pieces == 1
    assert surface.vertices_world.shape == (8, 3)
    closest, normal = surface.normal_at(np.array([1.0, 0.0, 0.7]))
    np.testing.assert_allclose(closest, [1.0, 0.0, 0.55], atol=1e-9)
    np.testing.assert_allclose(normal, [0.0, 0.0, 1.0], atol=1e-9)


def test_ascii_stl_loads(tmp_path: Path) -> None:
    path = tmp_path / "box.stl"
    path.write_bytes(trimesh.creation.box().export(file_type="stl_ascii").encode())
    assert MeshSurface(path=path, pos=(0, 0, 0)).is_convex


# ---------------------------------------------------------------------------- bounds, hostile files


def test_triangle_bound_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=2).export(path)  # 320 triangles
    monkeypatch.setattr(mesh_io, "MAX_MESH_TRIANGLES", 100)
    with pytest.raises(SurfaceError, match=r"320 triangles, allowed at most 100"):
        MeshSurface(path=path, pos=(0, 0, 0))
    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(subdivisions=2).export(obj)
    with pytest.raises(SurfaceError, match=r"allowed at most 100"):
        MeshSurface(path=obj, pos=(0, 0, 0))


def test_size_bound_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "box.stl"
    trimesh.creation.box().export(path)
    monkeypatch.setattr(mesh_io, "MAX_MESH_BYTES", 100)
    with pytest.raises(SurfaceError, match=r"684 bytes, allowed at most 100"):
        MeshSurface(path=path, pos=(0, 0, 0))


def test_extent_bound_names_the_scale(tmp_path: Path) -> None:
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=(2000.0, 500.0, 300.0)).export(path)  # drawn in millimetres
    with pytest.raises(SurfaceError, match=r"scale = 1.0 .*spans 2e\+03 m, at most 1000 m.*0\.001"):
        MeshSurface(path=path, pos=(0, 0, 0))
    assert MeshSurface(path=path, pos=(0, 0, 0), scale=0.001).is_convex
    # A scale whose product overflows, and a file whose own numbers do: the same error, no NaN.
    with pytest.raises(SurfaceError, match=r"MeshSurface.scale = 1e\+306 .*spans inf m"):
        MeshSurface(path=path, pos=(0, 0, 0), scale=1e306)
    huge = tmp_path / "huge.obj"
    huge.write_text(
        "v 0 0 0\nv 1e200 0 0\nv 0 1e200 0\nv 0 0 1e200\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
    )
    with pytest.raises(SurfaceError, match=r"spans 1e\+200 m, at most 1000 m$"):
        MeshSurface(path=huge, pos=(0, 0, 0))
    # Already in metres per millimetre: no hint to do what was done.
    with pytest.raises(SurfaceError, match=r"spans 2e\+03 m, at most 1000 m$"):
        MeshSurface(path=path, pos=(0, 0, 0), scale=1.0 - 1e-9)  # not 1: a scale was chosen
    # A small mesh far from its own origin (a site's coordinates): refused, naming the reach.
    far = tmp_path / "far.obj"
    corners = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    far.write_text(
        "".join(f"v {x + 1e15} {y} {z}\n" for x, y, z in corners)
        + "f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
    )
    with pytest.raises(SurfaceError, match=r"lies 1e\+15 m from its own origin, at most 1e\+06 m"):
        MeshSurface(path=far, pos=(0, 0, 0))


SECRET = "do-not-echo-4f2a"


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("junk.stl", b"\x00\x01" + SECRET.encode()),
        ("junk.obj", f"v 0 0 0\nv {SECRET} 1 1\nf 1 2 3\n".encode()),
        ("junk.ply", f"ply\nformat ascii 1.0\nelement vertex 3\n{SECRET}\nend_header\n".encode()),
        (
            "huge.ply",
            b"ply\nformat binary_little_endian 1.0\nelement face 4000000000\nend_header\n",
        ),
        ("junk.glb", b"glTF\x02\x00\x00\x00" + SECRET.encode()),
        ("outside.gltf", b'{"buffers": [{"uri": "../../etc/passwd", "byteLength": 9}]}'),
        ("junk.gltf", SECRET.encode()),
        ("point.obj", b"v 0 0 0\nv 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\nf 1 3 4\nf 2 3 4\nf 1 2 4\n"),
        ("empty.stl", bytes(80) + (0).to_bytes(4, "little")),
        ("no_faces.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"),
    ],
)
def test_hostile_file_is_a_surface_error_that_echoes_nothing(
    tmp_path: Path, name: str, content: bytes
) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(SurfaceError) as info:
        MeshSurface(path=path, pos=(0, 0, 0))
    message = str(info.value)
    assert name in message and SECRET not in message and "passwd" not in message.replace(name, "")


# ---------------------------------------------------------------------------- the true normal


def test_true_normal_is_the_smooth_one(tmp_path: Path) -> None:
    """On a coarse sphere (320 facets, ~12 deg apart) the normal follows the sphere, not the
    facet, and the closest point is on the mesh."""
    path = tmp_path / "ball.stl"
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    ball.export(path)
    surface = MeshSurface(path=path, pos=(0.0, 0.0, 1.0))
    rng = np.random.default_rng(2)
    u = rng.normal(size=(400, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    closest, normal = surface.normal_at(0.31 * u + [0.0, 0.0, 1.0])
    radial = (closest - [0.0, 0.0, 1.0]) / np.linalg.norm(closest - [0.0, 0.0, 1.0], axis=1)[
        :, None
    ]
    smooth_error = np.degrees(np.arccos(np.clip(np.sum(normal * radial, axis=1), -1.0, 1.0)))
    facets = ball.face_normals
    facet_error = np.degrees(np.arccos(np.clip((facets @ radial.T).max(axis=0), -1.0, 1.0)))
    assert smooth_error.max() < 1.5 < 4.0 < facet_error.max()
    assert np.all(np.linalg.norm(closest - [0.0, 0.0, 1.0], axis=1) <= 0.3 + 1e-9)


def test_on_a_sharp_edge_the_normal_is_the_face_the_pad_stands_on(tmp_path: Path) -> None:
    """A 10 mm step (tread z = 0 for y > 0, z = -0.01 beyond): a point above the edge reads the
    tread while the direction to it is within 45 deg of the tread's normal, the riser beyond."""
    profile = np.array(
        [[-0.2, -0.04], [0.2, -0.04], [0.2, 0.0], [0.0, 0.0], [0.0, -0.01], [-0.2, -0.01]]
    )
    fan = np.array([[4, 5, 0], [4, 0, 1], [4, 1, 2], [4, 2, 3]])  # from the re-entrant corner
    step = trimesh.creation.extrude_triangulation(profile, fan, 0.4)
    step.vertices = step.vertices[:, [2, 0, 1]] - [0.2, 0.0, 0.0]  # (y, z, x) -> (x, y, z)
    path = tmp_path / "step.obj"
    step.export(path)
    surface = MeshSurface(path=path, pos=(0.0, 0.0, 0.0))
    angles = np.radians([5.0, 20.0, 40.0, 50.0, 70.0])
    centre = 0.005 * np.stack([np.zeros(5), -np.sin(angles), np.cos(angles)], axis=1)
    closest, normal = surface.normal_at(centre)
    np.testing.assert_allclose(closest[:, 1:], 0.0, atol=1e-9)  # all on the edge
    np.testing.assert_allclose(normal[:3], [[0.0, 0.0, 1.0]] * 3, atol=1e-9)
    np.testing.assert_allclose(normal[3:], [[0.0, -1.0, 0.0]] * 2, atol=1e-9)
    # Off the edge nothing changes: over the tread, over the lower tread, beside the riser.
    _, n = surface.normal_at(
        np.array([[0.0, 0.05, 0.03], [0.0, -0.05, 0.02], [0.0, -0.003, -0.005]])
    )
    np.testing.assert_allclose(n, [[0, 0, 1], [0, 0, 1], [0, -1, 0]], atol=1e-9)


def _every_triangle(p: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The distance of each point to the mesh, testing every triangle."""
    corners = vertices[faces]
    d2 = [
        _closest_pairwise(p, *(np.broadcast_to(corners[k, j], p.shape) for j in range(3)))[0]
        for k in range(len(corners))
    ]
    return np.sqrt(np.min(d2, axis=0))


def test_closest_points_match_testing_every_triangle() -> None:
    rng = np.random.default_rng(4)
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    vertices = ball.vertices * [1.0, 0.7, 0.4] + rng.normal(scale=0.002, size=ball.vertices.shape)
    index = TriangleIndex.build(vertices, ball.faces)
    p = rng.normal(size=(300, 3)) * rng.choice([0.05, 0.3, 3.0], size=(300, 1))
    closest, _, _ = index.closest(p)
    np.testing.assert_allclose(
        np.linalg.norm(p - closest, axis=1), _every_triangle(p, vertices, ball.faces), atol=1e-12
    )


def test_a_pad_path_reads_the_closest_points_testing_every_triangle_would() -> None:
    # A pad's centre 5 cm over a bumpy curved sheet and a box's edge, in time order: the case
    # the seeds' bounds and the leaves' slabs are built for.
    rng = np.random.default_rng(7)
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.3)
    bumpy = ball.vertices * [1.0, 0.8, 0.5] + rng.normal(scale=0.001, size=ball.vertices.shape)
    box = trimesh.creation.box(extents=(0.2, 0.1, 0.05))
    for vertices, faces in ((bumpy, ball.faces), (box.vertices, box.faces)):
        index = TriangleIndex.build(vertices, faces)
        s = np.linspace(0.0, 1.0, 400)[:, None]
        start = vertices[faces[0]].mean(axis=0)
        end = vertices[faces[len(faces) // 2]].mean(axis=0)
        p = (1 - s) * start + s * end
        p += 0.05 * p / np.linalg.norm(p, axis=1, keepdims=True)  # outward, off the surface
        closest, _, _ = index.closest(p)
        np.testing.assert_allclose(
            np.linalg.norm(p - closest, axis=1), _every_triangle(p, vertices, faces), atol=1e-12
        )


def test_leaf_slabs_and_boxes_never_exceed_the_distance_to_their_triangles() -> None:
    rng = np.random.default_rng(5)
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    vertices = ball.vertices * [1.0, 0.6, 0.3]
    index = TriangleIndex.build(vertices, ball.faces)
    p = rng.normal(size=(200, 3)) * 0.2
    leaf = rng.integers(0, len(index.leaves), size=200)
    tri = index.corners[index.leaves[leaf]]  # (200, LEAF, 3, 3)
    true_d2 = np.min(
        [_closest_pairwise(p, tri[:, k, 0], tri[:, k, 1], tri[:, k, 2])[0] for k in range(LEAF)],
        axis=0,
    )
    slab = _slab_d2(
        p, index.centres[leaf], index.axes[leaf], index.thickness[leaf], index.spread[leaf]
    )
    box = _box_d2(p, index.lows[leaf], index.highs[leaf])
    assert np.all(slab <= true_d2 + 1e-15) and np.all(box <= true_d2 + 1e-15)
    assert np.mean(slab > box) > 0.2  # the slab is the tighter bound for many of them


# ---------------------------------------------------------------------------- decomposition


def test_concave_mesh_decomposes_into_convex_pieces(trough_file: Path) -> None:
    surface = MeshSurface(path=trough_file, pos=(0, 0, 0), concave="decompose")
    assert not surface.is_convex and surface.collision_pieces >= 3
    world = build_world([surface])
    names = [world.model.geom(g).name for g in world.surface_geom_ids[0]]
    assert names == [f"surface0/{k}" for k in range(surface.collision_pieces)]
    # the valley's floor is where the mesh says (within its facets' sag), its normal up
    closest, normal = surface.normal_at(np.array([0.0, 0.0, 0.05]))
    np.testing.assert_allclose(closest, [0.0, 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(normal, [0.0, 0.0, 1.0], atol=1e-3)


def test_pad_slides_across_pieces_without_losing_contact(trough_file: Path) -> None:
    """The pad pressed 2 mm into the valley's floor, the base driving it 8 cm across the valley
    (0.05 m/s): it touches at every physics step and meets several pieces."""
    probe = build_world([])
    tip = probe.data.site_xpos[probe.contact_site_id].copy()
    surface = MeshSurface(
        path=trough_file, pos=(tip[0], tip[1] + 0.04, tip[2] + 0.002), concave="decompose"
    )
    world = build_world([surface], arm_start=ARM_HOME)
    m, d = world.model, world.data
    pieces: set[int] = set()
    untouched = []
    for step in range(2200):
        d.ctrl[world.base_actuator_ids] = (0.0, -0.05 if step >= 300 else 0.0, 0.0)
        mujoco.mj_step(m, d)
        touching = [i for i, s in world.pad_contacts() if s == 0]
        if step >= 300 and not touching:
            untouched.append(step)
        pieces.update(int(g) for i in touching for g in d.contact.geom[i])
    assert untouched == []
    assert len(pieces - {world.pad_geom_id}) >= 2


def test_cache_is_reused_and_a_corrupt_one_rebuilt(
    trough_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = []
    real = decomposition.decompose

    def counting(*args: object) -> decomposition.Pieces:
        calls.append(1)
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr("sim.surfaces.mesh.decompose", counting)
    first = MeshSurface(path=trough_file, pos=(0, 0, 0), concave="decompose")
    assert calls == []  # the module's fixture decomposed it: this load reads the cache
    (cached,) = (trough_file.parent / CACHE_DIR).glob(f"{trough_file.name}.*.npz")
    cached.write_bytes(b"PK\x03\x04 not a zip")
    rebuilt = MeshSurface(path=trough_file, pos=(0, 0, 0), concave="decompose")
    assert calls == [1] and rebuilt.collision_pieces == first.collision_pieces
    MeshSurface(path=trough_file, pos=(0, 0, 0), concave="decompose")
    assert calls == [1]  # the rebuilt cache serves again
    # another file or other parameters are another key
    raw = trough_file.read_bytes()
    key = cache_key(raw, {"scale": 1.0, "tolerance": 0.003})
    assert key != cache_key(raw, {"scale": 1.0, "tolerance": 0.004})
    assert key != cache_key(raw + b" ", {"scale": 1.0, "tolerance": 0.003})


def test_open_sheet_is_thickened_and_decomposed(tmp_path: Path) -> None:
    """A valley exported as its face alone: thickened behind the side its winding faces."""
    xs = np.linspace(-0.1, 0.1, 5)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    vertices = np.stack([X, Y, 0.02 * (Y / 0.1) ** 2], -1).reshape(-1, 3)
    idx = np.arange(25).reshape(5, 5)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[1:, :-1].ravel(),
        idx[1:, 1:].ravel(),
        idx[:-1, 1:].ravel(),
    )
    sheet = trimesh.Trimesh(
        vertices, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    )
    path = tmp_path / "sheet.obj"
    sheet.export(path)
    surface = MeshSurface(path=path, pos=(0, 0, 0), tolerance=0.004, concave="decompose")
    assert surface.collision_pieces >= 1
    _, normal = surface.normal_at(np.array([0.0, 0.0, 0.03]))
    assert normal[2] > 0.999  # the winding's side, up (within a facet's turn)
    with pytest.raises(SurfaceError, match="open surface"):
        MeshSurface(path=path, pos=(0, 0, 0), concave="refuse")


def test_bad_decomposition_fields_are_named(tmp_path: Path) -> None:
    path = tmp_path / "box.stl"
    trimesh.creation.box().export(path)
    with pytest.raises(SurfaceError, match=r"MeshSurface\.tolerance = -1"):
        MeshSurface(path=path, pos=(0, 0, 0), tolerance=-1)
    with pytest.raises(SurfaceError, match=r"MeshSurface\.thickness = 0"):
        MeshSurface(path=path, pos=(0, 0, 0), thickness=0)
    with pytest.raises(SurfaceError, match=r"'decompose', 'exact', 'heightfield', 'refuse'"):
        MeshSurface(path=path, pos=(0, 0, 0), concave="hull")  # type: ignore[arg-type]


def test_two_bodies_in_one_file_are_not_convex(tmp_path: Path) -> None:
    two = trimesh.util.concatenate(
        [trimesh.creation.box(), trimesh.creation.box().apply_translation([3.0, 0.0, 0.0])]
    )
    path = tmp_path / "two.stl"
    two.export(path)
    with pytest.raises(SurfaceError, match=r"not convex \(a concavity .* mm deep\)"):
        MeshSurface(path=path, pos=(0, 0, 0), concave="refuse")

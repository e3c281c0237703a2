"""The pad's exact contact with a concave mesh (``concave = "exact"``): the contacts of a sphere
with the triangles themselves (the closest point of every triangle, tested one by one; two on an
inner corner, one on an edge), and the pad in a MuJoCo world touching the surface the mesh
describes, where the convex pieces' hulls tilt its contact off the surface's normal."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from sim.pad_contact import PadContact
from sim.surfaces import MeshSurface
from sim.surfaces.sphere_contact import SphereContacts, crease_edges
from sim.surfaces.triangle_search import _closest_pairwise
from sim.world import ARM_HOME, build_world
from tests.sim.test_mesh_surface import trough

R = 0.05  # the pad's radius [m]


@pytest.fixture(scope="module")
def trough_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return trough(tmp_path_factory.mktemp("exact") / "trough.stl")


def step_sheet(path: Path, riser: float) -> Path:
    """An open sheet along x (0.2 m): a lower tread (y < 0, z = 0), a riser of ``riser`` [m]
    facing -y at y = 0, an upper tread (y > 0); 4 quads across, 8 along x."""
    profile = [(-0.1, 0.0), (0.0, 0.0), (0.0, riser), (0.1, riser)]  # (y, z), toward +y
    xs = np.linspace(-0.1, 0.1, 9)
    verts = np.array([(x, y, z) for x in xs for y, z in profile])
    nprof = len(profile)
    faces = []
    for i in range(len(xs) - 1):
        for j in range(nprof - 1):
            a, b = i * nprof + j, i * nprof + j + 1
            c, d = a + nprof, b + nprof
            faces += [(a, c, d), (a, d, b)]  # counter-clockwise seen from above / from -y
    trimesh.Trimesh(verts, np.array(faces), process=False).export(path)
    return path


def _brute_distance(surface: MeshSurface, centre: np.ndarray) -> float:
    tri = surface.local_vertices[surface.local_faces]
    p = np.repeat(centre[None], len(tri), 0)
    d2, _ = _closest_pairwise(p, tri[:, 0], tri[:, 1], tri[:, 2])
    return float(np.sqrt(d2.min()))


def _query(surface: MeshSurface) -> SphereContacts:
    return SphereContacts(
        surface.local_vertices, surface.local_faces, surface.local_corner_normals, R
    )


# ---------------------------------------------------------------------------- the query


def test_the_nearest_contact_is_the_closest_point_of_any_triangle(trough_file: Path) -> None:
    surface = MeshSurface(path=trough_file, pos=(0, 0, 0), concave="exact")
    assert surface.exact_contact and not surface.is_convex and surface.collision_pieces == 0
    query = _query(surface)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):  # centres over the valley, 4-6 cm above it, moving about
        y = rng.uniform(-0.12, 0.12)
        centre = np.array(
            [rng.uniform(-0.1, 0.1), y, 0.01 * (y / 0.15) ** 2 + rng.uniform(0.04, 0.06)]
        )
        found = query.contacts(centre, R + 0.005)
        brute = _brute_distance(surface, centre)
        if brute > R + 0.005:
            assert found == []
            continue
        assert found, centre
        assert found[0].dist == pytest.approx(brute, abs=1e-12)
        assert np.linalg.norm(centre - found[0].point) == pytest.approx(brute, abs=1e-12)
        checked += 1
    assert checked > 200


def test_the_contact_normal_is_the_smooth_one(trough_file: Path) -> None:
    """On a smooth region the normal is the corner normals interpolated, as the ground truth
    reads it (the facets turn by 2.8° here), not the facet's."""
    surface = MeshSurface(path=trough_file, pos=(0, 0, 0), concave="exact")
    query = _query(surface)
    worst_facet = 0.0
    for y in np.linspace(-0.1, 0.1, 41):
        centre = np.array([0.01, y, 0.01 * (y / 0.15) ** 2 + 0.049])
        (contact,) = query.contacts(centre, R + 0.005)
        _, truth = surface.normal_at(contact.point)
        assert math.degrees(math.acos(min(1.0, float(contact.normal @ truth)))) < 0.01
        worst_facet = max(worst_facet, math.degrees(math.acos(min(1.0, float(
            (centre - contact.point) @ truth / contact.dist)))))  # fmt: skip
    assert worst_facet > 0.5  # the facets themselves are off by this much


def test_an_inner_corner_gives_two_contacts(tmp_path: Path) -> None:
    """A riser taller than the pad's radius: on the tread against the riser, the sphere touches
    both, with the normals of both."""
    surface = MeshSurface(
        path=step_sheet(tmp_path / "wall.obj", 0.08), pos=(0, 0, 0), concave="exact"
    )
    query = _query(surface)
    assert query.regions == 3  # the treads and the riser, split along the creases
    found = query.contacts(np.array([0.0, -0.0495, 0.0495]), R + 0.005)
    assert len(found) == 2
    normals = sorted((tuple(np.round(c.normal, 9)) for c in found), key=lambda n: n[2])
    assert normals == [(0.0, -1.0, 0.0), (0.0, 0.0, 1.0)]
    assert all(c.dist == pytest.approx(0.0495) for c in found)


def test_an_edge_is_one_contact_pointing_from_the_edge(tmp_path: Path) -> None:
    """A 1 cm step: on the lower tread the sphere also touches the step's upper edge (one
    contact though the riser and the upper tread both end there); rolled over the edge, the
    edge alone, its normal from the edge to the centre."""
    surface = MeshSurface(
        path=step_sheet(tmp_path / "step.obj", 0.01), pos=(0, 0, 0), concave="exact"
    )
    assert crease_edges(surface.local_vertices, surface.local_faces).any()
    query = _query(surface)
    centre = np.array([0.0, -0.029, 0.0499])
    found = query.contacts(centre, R + 0.005)
    assert len(found) == 2
    edge = [c for c in found if c.normal[2] < 0.99][0]
    np.testing.assert_allclose(edge.point, [0.0, 0.0, 0.01], atol=1e-12)
    np.testing.assert_allclose(
        edge.normal, (centre - edge.point) / np.linalg.norm(centre - edge.point), atol=1e-12
    )
    wall = MeshSurface(path=step_sheet(tmp_path / "wall.obj", 0.08), pos=(0, 0, 0), concave="exact")
    beyond = np.array([0.0, -0.02, 0.08 + 0.04])  # rolling over the 8 cm riser's top edge
    (only,) = _query(wall).contacts(beyond, R + 0.005)
    np.testing.assert_allclose(only.point, [0.0, 0.0, 0.08], atol=1e-12)
    np.testing.assert_allclose(only.normal, (beyond - only.point) / only.dist, atol=1e-12)


def test_a_far_sphere_has_no_contact(trough_file: Path) -> None:
    query = _query(MeshSurface(path=trough_file, pos=(0, 0, 0), concave="exact"))
    assert query.contacts(np.array([0.0, 0.0, 0.2]), R + 0.005) == []
    assert query.contacts(np.array([1.0, 0.0, 0.05]), R + 0.005) == []


# ---------------------------------------------------------------------------- in the world


def _slide(trough_path: Path, concave: str) -> tuple[list[int], list[float]]:
    """The pad pressed 2 mm into the valley, the base driving it 8 cm across it at 5 cm/s:
    the physics steps without a contact, and the angle [°] between the contact force's
    normal (MuJoCo's contact frames, depth-weighted) and the smooth normal under the pad."""
    probe = build_world([])
    tip = probe.data.site_xpos[probe.contact_site_id].copy()
    surface = MeshSurface(
        path=trough_path, pos=(tip[0], tip[1] + 0.04, tip[2] + 0.002), concave=concave
    )  # type: ignore[arg-type]
    world = build_world([surface], arm_start=ARM_HOME)
    m, d = world.model, world.data
    planes = PadContact(m, d, world.surfaces, world.pad_geom_id)
    assert bool(planes) == (concave == "exact")
    untouched, off = [], []
    for step in range(2200):
        d.ctrl[world.base_actuator_ids] = (0.0, -0.05 if step >= 300 else 0.0, 0.0)
        planes.update(d)
        mujoco.mj_step(m, d)
        touching = [i for i, s in world.pad_contacts() if s == 0]
        if step < 300:
            continue
        if not touching:
            untouched.append(step)
            continue
        n = np.zeros(3)
        for i in touching:
            sign = 1.0 if d.contact.geom2[i] == world.pad_geom_id else -1.0
            n += sign * max(-d.contact.dist[i], 0.0) * d.contact.frame[i][:3]
        _, truth = surface.normal_at(d.geom_xpos[world.pad_geom_id])
        off.append(math.degrees(math.acos(min(1.0, float(n @ truth / np.linalg.norm(n))))))
    return untouched, off


def test_the_pad_touches_the_mesh_not_the_hulls_of_its_pieces(trough_file: Path) -> None:
    untouched, off = _slide(trough_file, "exact")
    assert untouched == []
    pieces_untouched, pieces_off = _slide(trough_file, "decompose")
    assert pieces_untouched == []
    rms = float(np.sqrt(np.mean(np.square(pieces_off))))
    print(f"\ncontact normal off the surface's: exact max {max(off):.3f}°, convex pieces max "
          f"{max(pieces_off):.3f}° (RMS {rms:.3f}°)")  # fmt: skip
    assert max(off) < 0.2
    assert max(pieces_off) > 10 * max(off)

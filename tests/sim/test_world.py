"""The MuJoCo world (real MuJoCo): surfaces build and step, actuators track, the pad presses."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest

from controller.description import ARM_JOINTS, BASE_JOINTS, PAD_GEOM, tool_inertial
from sim.errors import SurfaceError, WorldError
from sim.surfaces import Cylinder, MeshSurface, Pipe, Plane, Sphere, Surface, WavyPanel
from sim.world import ARM_HOME, World, build_world


def start_tip() -> tuple[np.ndarray, np.ndarray]:
    """Pad tip position [m] and tool approach axis (contact_point z) at the default start."""
    world = build_world([])
    sid = world.contact_site_id
    return world.data.site_xpos[sid].copy(), world.data.site_xmat[sid].reshape(3, 3)[:, 2].copy()


TIP, APPROACH = start_tip()  # the tool points down at ARM_HOME: APPROACH ~ (0, 0, -1)


def rpy_facing(normal: np.ndarray) -> tuple[float, float, float]:
    """Roll and pitch (yaw 0) whose local +z is ``normal``."""
    n = normal / np.linalg.norm(normal)
    return (-math.asin(n[1]), math.atan2(n[0], n[2]), 0.0)


def box_stl(path: Path, half: float, binary: bool) -> Path:
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((v[a], v[b], v[c]), (v[a], v[c], v[d]))]
    if binary:
        out = bytearray(bytes(80) + struct.pack("<I", len(tris)))
        for t in tris:
            out += struct.pack("<12fH", 0, 0, 0, *np.ravel(t), 0)
        path.write_bytes(bytes(out))
    else:
        body = "".join(
            "facet normal 0 0 0\nouter loop\n"
            + "".join(f"vertex {x} {y} {z}\n" for x, y, z in t)
            + "endloop\nendfacet\n"
            for t in tris
        )
        path.write_text(f"solid box\n{body}endsolid box\n")
    return path


def bowl_obj(path: Path, radius: float = 0.15, depth: float = 0.06, n: int = 16) -> Path:
    """An open-topped bowl with a flat rim (concave): a grid of z = depth (r^2/R^2 - 1)."""
    lines, index = [], {}
    xs = np.linspace(-radius, radius, n)
    for i, x in enumerate(xs):
        for j, y in enumerate(xs):
            r2 = min((x * x + y * y) / radius**2, 1.0)
            lines.append(f"v {x} {y} {depth * (r2 - 1.0)}")
            index[i, j] = len(lines)
    for i in range(n - 1):
        for j in range(n - 1):
            lines.append(
                f"f {index[i, j]} {index[i + 1, j]} {index[i + 1, j + 1]} {index[i, j + 1]}"
            )
    path.write_text("\n".join(lines) + "\n")
    return path


def touching(kind: str, tmp_path: Path) -> Surface:
    """A surface of ``kind`` whose top is 2 mm above the pad tip at the start pose (a press)."""
    top = TIP + np.array([0.0, 0.0, 0.002])
    x, y, z = top
    if kind == "pipe":
        return Pipe(pos=(x, y, z - 0.25), rpy=(0, 0, math.pi / 2))
    if kind == "plane":
        return Plane(pos=tuple(top), size=(0.4, 0.4))
    if kind == "sphere":
        return Sphere(pos=(x, y, z - 0.6), radius=0.6)
    if kind == "cylinder":
        return Cylinder(pos=(x, y, z - 0.15), radius=0.15, length=0.8, rpy=(math.pi / 2, 0, 0))
    if kind == "wavy":  # a crest (x = wavelength / 4) under the tip
        return WavyPanel(pos=(x - 0.075, y, z - 0.02), size=(0.6, 0.6))
    if kind == "mesh_ascii":
        return MeshSurface(path=box_stl(tmp_path / "a.stl", 0.1, False), pos=(x, y, z - 0.1))
    if kind == "mesh_binary":
        return MeshSurface(path=box_stl(tmp_path / "b.stl", 0.1, True), pos=(x, y, z - 0.1))
    if kind == "mesh_heightfield":  # the bowl's flat floor under the tip
        bowl = bowl_obj(tmp_path / "bowl.obj", radius=0.3, depth=0.06, n=31)
        return MeshSurface(path=bowl, pos=(x, y, z + 0.06), concave="heightfield", resolution=0.01)
    raise AssertionError(kind)


KINDS = ["pipe", "plane", "sphere", "cylinder", "wavy", "mesh_ascii", "mesh_binary"]


@pytest.mark.parametrize("kind", [*KINDS, "mesh_heightfield"])
def test_every_surface_builds_presses_and_steps(kind: str, tmp_path: Path) -> None:
    surface = touching(kind, tmp_path)
    world = build_world([Plane(pos=(3.0, 3.0, 0.5)), surface])  # a bystander first
    m, d = world.model, world.data
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    contacts = world.pad_contacts()
    assert contacts and all(s == 1 for _, s in contacts), contacts
    force = np.zeros(6)
    normal_force = 0.0
    for i, _ in contacts:
        mujoco.mj_contactForce(m, d, i, force)
        normal_force += force[0]
    assert normal_force > 1.0
    # the pad rests where the surface's own normal says the surface is
    tip = d.site_xpos[world.contact_site_id]
    closest, normal = surface.normal_at(tip)
    assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
    assert np.linalg.norm(closest - tip) < 2e-3 and normal[2] > 0.9


def test_ids_resolve_to_the_named_objects() -> None:
    world = build_world([Pipe(pos=(0.0, 1.2, 0.9)), Plane(pos=(1.0, 0.0, 0.5))])
    m = world.model
    assert [m.joint(int(j)).name for j in m.dof_jntid[world.base_qvel_adr]] == list(BASE_JOINTS)
    assert [m.joint(int(j)).name for j in m.dof_jntid[world.arm_qvel_adr]] == list(ARM_JOINTS)
    assert m.geom(world.pad_geom_id).name == PAD_GEOM
    assert m.site(world.contact_site_id).name == "contact_point"
    assert m.site(world.tool0_site_id).name == "tool0"
    assert m.body(world.tool_body_id).name == "tool"
    assert [m.geom(g).name for g in world.surface_geom_ids[0]] == ["surface0"]
    assert len(world.fixture_geom_ids[0]) == 2 and world.fixture_geom_ids[1] == ()
    assert world.surface_of_geom(world.surface_geom_ids[1][0]) == 1
    assert world.surface_of_geom(world.floor_geom_id) is None
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(world.data.qpos[world.arm_qpos_adr], ARM_HOME)
    np.testing.assert_allclose(world.data.ctrl[world.arm_actuator_ids], ARM_HOME)
    gravcomp = {m.body(b).name: m.body_gravcomp[b] for b in range(m.nbody)}
    # arm links and the payload (tool + pad), as the UR compensates its configured payload
    assert (
        gravcomp["tool"] == 1.0 and gravcomp["pad_body"] == 1.0 and gravcomp["wrist_3_link"] == 1.0
    )
    assert sum(v == 1.0 for v in gravcomp.values()) == 8
    # surfaces collide only with the pad: no contact at the start
    assert world.data.ncon == 0


def test_build_world_rejects_bad_arguments() -> None:
    with pytest.raises(WorldError, match="timestep"):
        build_world([], timestep=0.0)
    with pytest.raises(WorldError, match="elbow_joint"):
        build_world([], arm_start=(0, -1.57, 4.0, -1.57, -1.57, 0))
    with pytest.raises(WorldError, match="base_start"):
        build_world([], base_start=(0.0, 0.0))


def test_base_tracks_a_world_velocity_target() -> None:
    world = build_world([], base_start=(0.5, -0.2, 0.7))
    m, d = world.model, world.data
    target = np.array([0.2, -0.1, 0.3])
    d.ctrl[world.base_actuator_ids] = target
    for _ in range(1000):
        mujoco.mj_step(m, d)
    velocity = d.qvel[world.base_qvel_adr]
    np.testing.assert_allclose(velocity, target, rtol=0.01)
    assert abs(d.qvel[world.base_qvel_adr[0]] - 0.2) < 0.01 * 0.2


@pytest.mark.parametrize("arm_start", [ARM_HOME, (0.5, -0.6, 0.9, -1.8, -1.57, 0.3)])
def test_arm_holds_its_start_pose_under_gravity(arm_start: tuple[float, ...]) -> None:
    world = build_world([], arm_start=arm_start)
    m, d = world.model, world.data
    worst = 0.0
    for _ in range(2000):
        mujoco.mj_step(m, d)
        worst = max(worst, float(np.abs(d.qpos[world.arm_qpos_adr] - arm_start).max()))
    assert worst < 1e-3


def test_mujoco_geometry_matches_normal_at(tmp_path: Path) -> None:
    """Ray casts on the compiled geoms land where ``normal_at`` puts the surface."""
    wave = WavyPanel(pos=(2.0, 0.0, 0.4), rpy=(0.0, 0.0, 0.4), resolution=0.005)
    box = MeshSurface(path=box_stl(tmp_path / "b.stl", 0.1, True), pos=(0, 2, 0.3), rpy=(0, 0, 1))
    bowl = MeshSurface(
        path=bowl_obj(tmp_path / "bowl.obj"), pos=(-2, 0, 0.5), concave="heightfield"
    )
    world = build_world([wave, box, bowl])
    m, d = world.model, world.data
    rng = np.random.default_rng(3)
    geom = np.zeros(1, dtype=np.int32)
    for k, (surface, spread) in enumerate([(wave, 0.3), (box, 0.07), (bowl, 0.1)]):
        for xy in rng.uniform(-spread, spread, (20, 2)):
            start = np.array([surface.pos[0] + xy[0], surface.pos[1] + xy[1], 2.0])
            dist = mujoco.mj_ray(m, d, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
            assert int(geom[0]) == world.surface_geom_ids[k][0]
            hit = start - np.array([0.0, 0.0, dist])
            closest, _ = surface.normal_at(hit)
            assert np.linalg.norm(closest - hit) < 1e-3, (k, hit, closest)


def test_pressing_a_plane_makes_a_contact_force() -> None:
    """Drive the tool 3 mm past a plane set 5 mm beyond its tip; read the contact force."""
    plane = Plane(pos=tuple(TIP + 0.005 * APPROACH), size=(0.4, 0.4), rpy=rpy_facing(-APPROACH))
    world = build_world([plane])
    m, d = world.model, world.data
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, world.contact_site_id)
    dq = np.linalg.pinv(jac[:, world.arm_qvel_adr]) @ (0.008 * APPROACH)
    q0 = np.array(ARM_HOME)
    for step in range(700):
        d.ctrl[world.arm_actuator_ids] = q0 + min(step / 300, 1.0) * dq
        mujoco.mj_step(m, d)
    contacts = world.pad_contacts()
    assert len(contacts) == 1 and contacts[0][1] == 0
    i = contacts[0][0]
    force = np.zeros(6)
    mujoco.mj_contactForce(m, d, i, force)
    penetration = -d.contact.dist[i]
    normal = d.contact.frame[i, :3]
    assert abs(abs(normal @ plane.face_normal) - 1.0) < 1e-6
    assert 10.0 < force[0] < 500.0 and 0.0 < penetration < 1e-3
    # MuJoCo's soft contact at rest: f = K imp r / R (K, imp from the pad's solref/solimp).
    row = d.contact.efc_address[i]
    stiffness, _, imp, _ = d.efc_KBIP[row]
    effective = stiffness * imp / d.efc_R[row]  # [N/m]
    assert force[0] == pytest.approx(effective * penetration, rel=0.05)
    # The F/T sensor reads what wrist_3_link applies to the tool: minus (contact + weight).
    frame = d.contact.frame[i].reshape(3, 3)  # rows: normal (geom1 -> geom2), tangents
    on_pad = force[:3] @ frame * (-1.0 if d.contact.geom[i, 0] == world.pad_geom_id else 1.0)
    np.testing.assert_allclose(on_pad @ plane.face_normal, force[0], rtol=1e-6)
    weight = np.array([0.0, 0.0, -9.81 * tool_inertial().mass])
    site = d.site_xmat[world.tool0_site_id].reshape(3, 3)
    ft_world = site @ d.sensordata[world.ft_force_adr : world.ft_force_adr + 3]
    np.testing.assert_allclose(ft_world, -(on_pad + weight), atol=0.02 * force[0])


def test_heightfield_surface_rejected_without_option(tmp_path: Path) -> None:
    with pytest.raises(SurfaceError, match="convex hull"):
        MeshSurface(path=bowl_obj(tmp_path / "bowl.obj"), pos=(0, 0, 0), concave="refuse")


def test_world_is_a_frozen_record() -> None:
    world = build_world([])
    assert isinstance(world, World)
    with pytest.raises(AttributeError):
        world.pad_geom_id = 3  # type: ignore[misc]

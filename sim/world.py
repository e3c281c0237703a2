"""The MuJoCo world: the robot description, a floor, the surfaces, actuators and solver options.

The robot comes from ``controller/description/rbkairos_ur5e.xml`` unchanged (its link lengths,
masses and pad contact parameters are not restated here). What the builder adds:

* a floor plane at z = 0 and the surfaces (static world geoms, contype = conaffinity = 1, so they
  collide with the pad, the only collidable robot geom, and never with each other or the floor);
  a mesh touched exactly (``concave = "exact"``) is drawn only, and its contact planes
  (``sim.pad_contact``) collide with the pad alone;
* ``velocity`` actuators on ``base_x``, ``base_y`` (world axes) and ``base_yaw``: the base tracks
  a world-frame velocity target with the time constant :data:`BASE_TIME_CONSTANT`;
* ``position`` actuators on the six arm joints (:data:`ARM_KP`, critically damped per joint),
  and ``gravcomp = 1`` on the arm link bodies and the tool (the UR's gravity model and its
  configured payload; the F/T sensor still reads the tool's weight);
* options ``cone = elliptic`` (a sliding pad chatters with the pyramidal cone) and
  ``integrator = implicitfast`` (actuator damping integrated implicitly: stiff gains are stable
  at 1 ms).

Gains are scaled by the joint-space inertia of the start pose (``kv = M_ii / tau`` for the base,
``kv = 2 zeta sqrt(kp M_ii)`` for the arm), so they follow the description's masses. Actuator
controls are clamped to the description's limits: base velocity targets [m/s, rad/s] to its
velocity limits, arm position targets [rad] to the joint ranges.

The brush's compliance is the description's ``pad_compression`` slide joint (8 kN/m, 120 N s/m):
MuJoCo's contact stiffness is normalised by the effective mass at the contact, so a pad spring
written as contact ``solref`` would not be 8 kN/m. The pad's own contact (``solref`` 0.02 s,
critically damped) is soft enough not to chatter when the pad slides at 1 ms steps. Its
impedance (``solimp`` 0.9 at no penetration, 0.99 from 3 mm) leaves the loaded pad a few tenths
of a millimetre into the surface: with 0.95 it stood 2 µm deep on a mesh's convex pieces, and
the micrometres by which neighbouring pieces' hulls differ threw it off for a physics step at
each hand-over (61 one-tick losses on the hard suite's saddle, 0 now; the pipe's figures
improved a little: 1.191 → 1.127 N RMSE).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from controller.description import (
    ARM_JOINTS,
    BASE_JOINTS,
    CONTACT_FRAME,
    FLANGE_FRAME,
    FT_FORCE_SENSOR,
    FT_TORQUE_SENSOR,
    MJCF_PATH,
    PAD_GEOM,
    TOOL_BODY,
    joint_limits,
)
from sim.errors import SimError, SurfaceError, WorldError
from sim.surfaces import MeshSurface, Surface, SurfaceGeoms
from sim.surfaces.contact_planes import PROXY_BIT

ARM_HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
"""UR's home pose [rad], tool pointing down in front of the base (scenarios start elsewhere:
``sim.scenario.DEFAULT_ARM_START``)."""

ARM_KP = 15000.0
"""Stiffness of the arm's position servos [N m/rad]."""

ARM_DAMPING_RATIO = 1.0
"""Damping ratio of each arm position servo at the start pose."""

BASE_TIME_CONSTANT = 0.01
"""Time constant of the base's velocity tracking [s]."""

FLOOR_GEOM = "floor"


@dataclass(frozen=True, slots=True)
class World:
    """A compiled world and the ids a simulator needs.

    Attributes:
        model: the compiled model.
        data: its state (mutable).
        surfaces: the surfaces, in the order given to :func:`build_world`.
        base_qpos_adr, base_qvel_adr: addresses of base_x, base_y, base_yaw, shape (3,).
        arm_qpos_adr, arm_qvel_adr: addresses of the arm joints in ARM_JOINTS order, shape (6,).
        base_actuator_ids: velocity actuators [m/s, rad/s] in BASE_JOINTS order, shape (3,).
        arm_actuator_ids: position actuators [rad] in ARM_JOINTS order, shape (6,).
        pad_geom_id: the brush pad.
        tool_body_id: the body past the flange.
        tool0_site_id: the flange frame (the F/T sensor's frame).
        contact_site_id: the pad tip (task frame).
        ft_force_adr, ft_torque_adr: sensordata addresses of the wrist F/T force [N] and
            torque [N m] (3 each): MuJoCo's force/torque sensors, the interaction between the
            tool body and wrist_3_link, expressed in the tool0 frame.
        floor_geom_id: the floor plane.
        surface_geom_ids: per surface, the geoms of its working surface (a decomposed mesh:
            one per convex piece; an exact one: its contact planes; ``sim.robot`` adds the
            pad's contacts with them into one).
        fixture_geom_ids: per surface, its other collidable geoms (e.g. pipe supports).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    surfaces: tuple[Surface, ...]
    base_qpos_adr: np.ndarray
    base_qvel_adr: np.ndarray
    arm_qpos_adr: np.ndarray
    arm_qvel_adr: np.ndarray
    base_actuator_ids: np.ndarray
    arm_actuator_ids: np.ndarray
    pad_geom_id: int
    tool_body_id: int
    tool0_site_id: int
    contact_site_id: int
    ft_force_adr: int
    ft_torque_adr: int
    floor_geom_id: int
    surface_geom_ids: tuple[tuple[int, ...], ...]
    fixture_geom_ids: tuple[tuple[int, ...], ...]

    def surface_of_geom(self, geom_id: int) -> int | None:
        """Index of the surface whose working surface ``geom_id`` belongs to, else None."""
        for k, ids in enumerate(self.surface_geom_ids):
            if geom_id in ids:
                return k
        return None

    def pad_contacts(self) -> list[tuple[int, int | None]]:
        """Current contacts of the pad: (contact index, surface index or None for other geoms)."""
        n = self.data.ncon
        if n == 0:
            return []
        geoms = self.data.contact.geom[:n]
        hits = np.flatnonzero((geoms == self.pad_geom_id).any(axis=1))
        out = []
        for i in hits:
            other = int(geoms[i, 0] if geoms[i, 1] == self.pad_geom_id else geoms[i, 1])
            out.append((int(i), self.surface_of_geom(other)))
        return out


def _check_start(name: str, value: object, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise WorldError(f"build_world {name} = {value!r} is not allowed: must be {n} numbers")
    return arr


def build_world(
    surfaces: Sequence[Surface],
    *,
    timestep: float = 0.001,
    base_start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    arm_start: Sequence[float] = ARM_HOME,
) -> World:
    """Build the robot, floor and surfaces into a compiled MuJoCo world at its start state.

    Args:
        surfaces: the surfaces, each added as ``surface<k>`` (k = position in the sequence).
        timestep: integration step [s].
        base_start: base x [m], y [m], yaw [rad] in the world.
        arm_start: arm joint angles [rad] in ARM_JOINTS order; also the arm servos' targets.

    Returns:
        The world after ``mj_forward`` at the start state (base velocity targets zero).

    Raises:
        WorldError: an argument is out of range.
        SurfaceError: MuJoCo refused a surface's geometry.
    """
    try:
        dt = float(timestep)
    except (TypeError, ValueError):
        dt = math.nan
    if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
        raise WorldError(
            f"build_world timestep = {timestep!r} is not allowed: must be in (0, 0.01] s"
        )
    base0 = _check_start("base_start", base_start, 3)
    arm0 = _check_start("arm_start", arm_start, 6)
    limits = joint_limits()
    outside = (arm0 < limits.lower) | (arm0 > limits.upper)
    if outside.any():
        bad = [ARM_JOINTS[i] for i in np.flatnonzero(outside)]
        raise WorldError(
            f"build_world arm_start = {tuple(arm0)} is not allowed: {bad} outside the joint limits "
            f"{list(zip(limits.lower, limits.upper, strict=True))} rad"
        )
    surfaces = tuple(surfaces)

    spec = mujoco.MjSpec.from_file(str(MJCF_PATH))
    spec.option.timestep = dt
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    floor = spec.worldbody.add_geom()
    floor.name = FLOOR_GEOM
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = np.array([0.0, 0.0, 0.05])
    floor.rgba = np.array([0.8, 0.8, 0.78, 1.0])
    floor.contype = floor.conaffinity = 1
    floor.priority = -1  # the pad's contact parameters govern a pad-floor contact
    light = spec.worldbody.add_light()
    light.pos = np.array([0.0, 0.0, 4.0])
    light.dir = np.array([0.0, 0.0, -1.0])

    for name in ARM_JOINTS:
        spec.joint(name).parent.gravcomp = 1.0
    # The UR compensates its configured payload too (mass and centre of gravity set on the
    # pendant); the F/T sensor still feels the tool's weight, as the real one does.
    spec.body(TOOL_BODY).gravcomp = 1.0
    for body in spec.body(TOOL_BODY).bodies:
        body.gravcomp = 1.0

    added: list[SurfaceGeoms] = [s.add_to(spec, f"surface{k}") for k, s in enumerate(surfaces)]
    if any(isinstance(s, MeshSurface) and s.exact_contact for s in surfaces):
        spec.geom(PAD_GEOM).conaffinity |= PROXY_BIT  # the contact planes collide with it alone

    for name, limit in zip(BASE_JOINTS, limits.base_velocity, strict=True):
        act = spec.add_actuator()
        act.name = f"{name}/velocity"
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.target = name
        act.set_to_velocity(kv=1.0)  # rescaled below from the compiled inertia
        act.ctrlrange = np.array([-limit, limit])
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for name, lo, hi in zip(ARM_JOINTS, limits.lower, limits.upper, strict=True):
        act = spec.add_actuator()
        act.name = f"{name}/position"
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.target = name
        act.set_to_position(kp=ARM_KP, kv=1.0)  # kv rescaled below
        act.ctrlrange = np.array([lo, hi])
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE

    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo's compiler error, e.g. a degenerate mesh
        raise SurfaceError(f"MuJoCo could not compile the world: {exc}") from exc
    data = mujoco.MjData(model)

    def ids(kind: mujoco.mjtObj, names: Sequence[str]) -> np.ndarray:
        out = np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=int)
        if (out < 0).any():
            raise SimError(f"the compiled world lacks some of {list(names)}")
        return out

    base_j = ids(mujoco.mjtObj.mjOBJ_JOINT, BASE_JOINTS)
    arm_j = ids(mujoco.mjtObj.mjOBJ_JOINT, ARM_JOINTS)
    base_act = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, [f"{n}/velocity" for n in BASE_JOINTS])
    arm_act = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, [f"{n}/position" for n in ARM_JOINTS])
    base_qpos, base_qvel = model.jnt_qposadr[base_j].copy(), model.jnt_dofadr[base_j].copy()
    arm_qpos, arm_qvel = model.jnt_qposadr[arm_j].copy(), model.jnt_dofadr[arm_j].copy()

    data.qpos[base_qpos] = base0
    data.qpos[arm_qpos] = arm0
    mujoco.mj_forward(model, data)

    # gains from the start pose's joint-space inertia (diagonal, including armature)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    m_diag = np.diag(inertia)
    for act, dof in zip(base_act, base_qvel, strict=True):
        kv = m_diag[dof] / BASE_TIME_CONSTANT
        model.actuator_gainprm[act, 0] = kv
        model.actuator_biasprm[act, 2] = -kv
    for act, dof in zip(arm_act, arm_qvel, strict=True):
        kv = 2.0 * ARM_DAMPING_RATIO * math.sqrt(ARM_KP * m_diag[dof])
        model.actuator_biasprm[act, 2] = -kv

    data.ctrl[base_act] = 0.0
    data.ctrl[arm_act] = arm0
    mujoco.mj_forward(model, data)

    def geom_ids(names: Sequence[str]) -> tuple[int, ...]:
        return tuple(int(i) for i in ids(mujoco.mjtObj.mjOBJ_GEOM, names))

    sensor = ids(mujoco.mjtObj.mjOBJ_SENSOR, [FT_FORCE_SENSOR, FT_TORQUE_SENSOR])
    return World(
        model=model,
        data=data,
        surfaces=surfaces,
        base_qpos_adr=base_qpos,
        base_qvel_adr=base_qvel,
        arm_qpos_adr=arm_qpos,
        arm_qvel_adr=arm_qvel,
        base_actuator_ids=base_act,
        arm_actuator_ids=arm_act,
        pad_geom_id=int(ids(mujoco.mjtObj.mjOBJ_GEOM, [PAD_GEOM])[0]),
        tool_body_id=int(ids(mujoco.mjtObj.mjOBJ_BODY, [TOOL_BODY])[0]),
        tool0_site_id=int(ids(mujoco.mjtObj.mjOBJ_SITE, [FLANGE_FRAME])[0]),
        contact_site_id=int(ids(mujoco.mjtObj.mjOBJ_SITE, [CONTACT_FRAME])[0]),
        ft_force_adr=int(model.sensor_adr[sensor[0]]),
        ft_torque_adr=int(model.sensor_adr[sensor[1]]),
        floor_geom_id=geom_ids([FLOOR_GEOM])[0],
        surface_geom_ids=tuple(geom_ids(g.working) for g in added),
        fixture_geom_ids=tuple(geom_ids(g.fixtures) for g in added),
    )

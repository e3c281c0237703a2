"""``SimRobot``: the ``controller.robot_io.Robot`` protocol on the MuJoCo world.

Lockstep by default: ``write`` advances the world by one control period (several physics
steps), so a run is deterministic for a seed and as fast as the machine allows. ``paced=True``
holds each period to wall-clock time (the controller service's simulated target).

What the controller sees (``read``) is what a real robot would report: joint encoders, the
drive's odometry (which slip makes drift), and the F/T sensor model. What really happens
(``truth``) is for metrics only: the true contact force along the true surface normal, the
tool's true tilt and tangential speed, the base's true velocity.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from controller.description import joint_limits
from controller.robot_io import Command, Feedback
from sim.arm_servo import SpeedjServo
from sim.base_drive import BaseDrive
from sim.disturbances import Disturbances
from sim.ft_sensor import FtSensor
from sim.noise import NormalStream
from sim.pad_contact import PadContact
from sim.world import World

PAD_BODY = "pad_body"


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground truth at one instant (world frame).

    Attributes:
        press_force: contact force on the pad along the true surface normal [N] (0 off contact).
        in_contact: the pad touches a working surface.
        contact_point: the pad tip (contact_point site) [m], (3,).
        surface_normal: true outward normal at the surface point closest to the pad's centre
            (on a sharp edge, of the face the pad stands on), (3,).
        surface_index: which surface that is.
        tilt: angle between the tool axis and the inward normal [rad].
        tangential_speed: speed of the pad tip along the surface [m/s].
        tangential_velocity_tool: velocity of the pad tip along the surface in tool-frame
            x, y [m/s], (2,): the coordinates the hybrid task commands.
        base_velocity: true base twist in base_link (v_x, v_y, ω), (3,).
        base_pose: true base pose in the world (x, y, yaw), (3,).
    """

    press_force: float
    in_contact: bool
    contact_point: np.ndarray
    surface_normal: np.ndarray
    surface_index: int
    tilt: float
    tangential_speed: float
    tangential_velocity_tool: np.ndarray
    base_velocity: np.ndarray
    base_pose: np.ndarray


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice when they are consecutive and ascending, else as they are."""
    first = int(ids[0])
    return (
        slice(first, first + len(ids))
        if np.array_equal(ids, np.arange(first, first + len(ids)))
        else ids
    )


class SimRobot:
    """A simulated rbKairos + UR5e in a World, with the disturbance profile applied.

    ``delayed_ticks``: control periods by which the caller delays every command before it
    reaches ``write`` (``sim.world_process``: 1); the arm's latency
    (``disturbances.arm.latency_ticks``, counted from the reading a command answers) includes
    them, so the servo queues only the rest.
    """

    def __init__(
        self,
        world: World,
        disturbances: Disturbances | None = None,
        control_dt: float = 0.002,
        paced: bool = False,
        delayed_ticks: int = 0,
    ) -> None:
        self.world = world
        self.model, self.data = world.model, world.data
        self.disturbances = disturbances or Disturbances()
        physics_dt = float(self.model.opt.timestep)
        self.substeps = max(1, round(control_dt / physics_dt))
        self.control_dt = self.substeps * physics_dt
        self.physics_dt = physics_dt
        self.paced = paced
        rng_ft, rng_base, rng_tool = np.random.default_rng(self.disturbances.seed).spawn(3)
        self.tool_noise = NormalStream(rng_tool)
        self.ft = FtSensor(self.disturbances.ft, rng_ft, self.control_dt)
        self.drive = BaseDrive(self.disturbances.base, rng_base, self.control_dt)
        limits = joint_limits()
        q0 = self.data.qpos[world.arm_qpos_adr].copy()
        # The UR's latency counts from the reading a command answers: periods the caller already
        # holds each command for (``sim.world_process``) are part of it.
        queued = max(self.disturbances.arm.latency_ticks - int(delayed_ticks), 0)
        self.servo = SpeedjServo(q0, limits.velocity, limits.arm_acceleration, queued)
        self.odom_pose = self.data.qpos[world.base_qpos_adr].copy()  # odom starts on the truth
        self.base_command = np.zeros(3)
        self.odom_velocity = np.zeros(3)
        self.base_velocity_true = np.zeros(3)
        self.t = 0.0
        self._wall_start: float | None = None
        self._pad_body = self.model.body(PAD_BODY).id
        self._spin_phase = 0.0
        self._force6 = np.zeros(6)
        self._velocity6 = np.zeros(6)
        self._pad_geom = world.pad_geom_id
        # None without an exact mesh: the substep loop then tests one reference, nothing more.
        planes = PadContact(self.model, self.data, world.surfaces, world.pad_geom_id)
        self._pad_contact = planes if planes else None
        self._surface_of_geom = {g: k for k, ids in enumerate(world.surface_geom_ids) for g in ids}
        self.pad_force_world = np.zeros(3)
        self.pad_normal_force = 0.0
        self.pad_surface = -1
        # Indices into MuJoCo's arrays as slices where consecutive (as build_world makes them):
        # a slice reads a view, an index array copies through numpy's fancy indexing.
        self._arm_ctrl = _as_slice(world.arm_actuator_ids)
        self._base_ctrl = _as_slice(world.base_actuator_ids)
        self._arm_qpos = _as_slice(world.arm_qpos_adr)
        self._arm_qvel = _as_slice(world.arm_qvel_adr)
        self.base_qpos_index = _as_slice(world.base_qpos_adr)  # also for the raw truth
        self._base_qvel = _as_slice(world.base_qvel_adr)
        self._yaw_qpos = int(world.base_qpos_adr[2])

    # --- Robot protocol -----------------------------------------------------------------------

    def read(self) -> Feedback:
        v = np.empty(25)
        self.read_into(v)
        return Feedback(
            stamp=float(v[0]),
            q_arm=v[4:10],
            qd_arm=v[10:16],
            base_pose=v[1:4],
            base_velocity=v[16:19],
            wrench_sensor=v[19:25],
        )

    def read_into(self, out: np.ndarray) -> None:
        """``read()`` written flat into ``out`` (25,): stamp, base pose (3), arm angles (6), arm
        speeds (6), base twist (3), wrench (6); the same reading, without the object."""
        d, w = self.data, self.world
        out[0] = self.t
        out[1:4] = self.odom_pose
        out[4:10] = d.qpos[self._arm_qpos]
        out[10:16] = d.qvel[self._arm_qvel]
        out[16:19] = self.odom_velocity
        out[19:25] = self.ft.read(-d.sensordata[w.ft_force_adr : w.ft_force_adr + 6])

    def write(self, command: Command) -> None:
        m, d = self.model, self.data
        self.base_command = np.asarray(command.base_velocity, dtype=float)
        self.servo.command(command.qd_arm)
        qd_arm = self.servo.next_command()
        # The drive and the brush change slowly against the 2 ms period: one update per tick.
        (vx, vy, vw), slip = self.drive.step(self.base_command.tolist())
        yaw = float(d.qpos[self._yaw_qpos])
        c, s = math.cos(yaw), math.sin(yaw)
        d.ctrl[self._base_ctrl] = (c * vx - s * vy, s * vx + c * vy, vw)
        self._apply_tool_disturbance()
        ctrl, arm = d.ctrl, self._arm_ctrl
        servo_step, physics_dt = self.servo.step, self.physics_dt
        planes = self._pad_contact
        for _ in range(self.substeps):
            ctrl[arm] = servo_step(qd_arm, physics_dt)
            if planes is not None:
                planes.update(d)
            mujoco.mj_step(m, d)
        self._update_contact()
        # After this period's physics, on floats (three axes): the true chassis twist, the
        # odometry's (true motion plus the wheel motion lost to slip) and its pose.
        true = self._chassis_velocity()
        ov = [true[0] + slip[0], true[1] + slip[1], true[2] + slip[2]]
        self.base_velocity_true = np.array(true)
        self.odom_velocity = np.array(ov)
        ox, oy, oyaw = self.odom_pose.tolist()
        co, so = math.cos(oyaw), math.sin(oyaw)
        dt = self.control_dt
        self.odom_pose[:] = (
            ox + (co * ov[0] - so * ov[1]) * dt,
            oy + (so * ov[0] + co * ov[1]) * dt,
            oyaw + ov[2] * dt,
        )
        self.t += self.control_dt
        if self.paced:
            if self._wall_start is None:
                self._wall_start = time.monotonic() - self.t
            delay = self._wall_start + self.t - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    # --- ground truth -------------------------------------------------------------------------

    def truth(self) -> Truth:
        """Ground truth now (world frame); see ``Truth``."""
        d, w = self.data, self.world
        tip = d.site_xpos[w.contact_site_id].copy()
        R_tool = d.site_xmat[w.contact_site_id].reshape(3, 3)
        z_tool = R_tool[:, 2]
        # The surface is read at the closest point to the pad's centre: where a sphere touches,
        # also on an edge, where the point nearest the tip may lie on the far side (a step's
        # riser while the pad still stands on its tread).
        centre = d.geom_xpos[w.pad_geom_id]
        surface_index = self.pad_surface
        in_contact = surface_index >= 0
        if not in_contact:
            surface_index = self._nearest_surface(centre)
        if surface_index >= 0:
            _, normal = w.surfaces[surface_index].normal_at(centre)
        else:
            normal = -z_tool
        press = max(float(self.pad_force_world @ normal), 0.0) if in_contact else 0.0
        v_lin = self.tip_velocity()
        v_tan = v_lin - normal * float(normal @ v_lin)
        return Truth(
            press_force=press,
            in_contact=in_contact,
            contact_point=tip,
            surface_normal=normal,
            surface_index=surface_index,
            tilt=math.acos(max(-1.0, min(1.0, -float(normal @ z_tool)))),
            tangential_speed=float(np.linalg.norm(v_tan)),
            tangential_velocity_tool=(v_tan @ R_tool)[:2],
            base_velocity=self.chassis_velocity(),
            base_pose=d.qpos[w.base_qpos_adr].copy(),
        )

    def tip_velocity(self) -> np.ndarray:
        """Linear velocity of the pad tip (contact_point site) in the world [m/s], (3,)."""
        vel = self._velocity6
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.world.contact_site_id, vel, 0
        )
        return vel[3:].copy()

    def _update_contact(self) -> None:
        """The pad's contact with the working surfaces after this period's physics: total force
        on the pad (world), its normal part, and which surface (−1 when none)."""
        m, d = self.model, self.data
        fx = fy = fz = 0.0
        normal_sum = 0.0
        surface = -1
        n = d.ncon
        if n:
            contact = d.contact
            geoms = contact.geom[:n].tolist()  # a contact or two: plain ints beat a numpy mask
            pad = self._pad_geom
            for i, (g0, g1) in enumerate(geoms):
                if pad not in (g0, g1):
                    continue
                k = self._surface_of_geom.get(g1 if g0 == pad else g0)
                if k is None:
                    continue
                force6 = self._force6
                mujoco.mj_contactForce(m, d, i, force6)
                # The contact frame's rows are its axes in the world: f_world = frameᵀ f.
                a = contact.frame[i].tolist()
                f0, f1, f2 = force6[:3].tolist()
                sign = -1.0 if g0 == pad else 1.0  # the force acts on geom 1, by geom 0
                fx += sign * (a[0] * f0 + a[3] * f1 + a[6] * f2)
                fy += sign * (a[1] * f0 + a[4] * f1 + a[7] * f2)
                fz += sign * (a[2] * f0 + a[5] * f1 + a[8] * f2)
                normal_sum += f0
                surface = k
        self.pad_force_world = np.array((fx, fy, fz))
        self.pad_normal_force = normal_sum
        self.pad_surface = surface

    def chassis_velocity(self) -> np.ndarray:
        """The base's true twist in base_link (v_x, v_y, ω), from the world's state."""
        return np.array(self._chassis_velocity())

    def _chassis_velocity(self) -> tuple[float, float, float]:
        d = self.data
        qx, qy, qw = d.qvel[self._base_qvel].tolist()
        yaw = float(d.qpos[self._yaw_qpos])
        c, s = math.cos(yaw), math.sin(yaw)
        return (c * qx + s * qy, -s * qx + c * qy, qw)

    def _nearest_surface(self, point: np.ndarray) -> int:
        best, best_d = -1, math.inf
        for k, surface in enumerate(self.world.surfaces):
            closest, _ = surface.normal_at(point)
            dist = float(np.linalg.norm(closest - point))
            if dist < best_d:
                best, best_d = k, dist
        return best

    def _apply_tool_disturbance(self) -> None:
        """The spinning brush: friction torque about the tool axis and vibration, both
        proportional to the pressing force (zero off contact), held for one control period."""
        p = self.disturbances.tool
        xfrc = self.data.xfrc_applied[self._pad_body]
        if p is None or p.spin_rpm == 0.0:
            xfrc[:] = 0.0
            return
        f_normal = self.pad_normal_force
        self._spin_phase += 2.0 * math.pi * p.spin_rpm / 60.0 * self.control_dt
        r = self.data.xmat[self._pad_body].tolist()  # R row-major; three axes: plain floats
        vib = p.vibration * f_normal * math.sin(self._spin_phase)
        half = p.vibration * f_normal * 0.5
        lx, ly = (half * z for z in self.tool_noise.floats(2))
        torque = -p.spin_friction * f_normal  # about the tool axis
        xfrc[:] = (
            r[0] * lx + r[1] * ly + r[2] * vib,
            r[3] * lx + r[4] * ly + r[5] * vib,
            r[6] * lx + r[7] * ly + r[8] * vib,
            r[2] * torque,
            r[5] * torque,
            r[8] * torque,
        )


def raw_truth_into(robot: SimRobot, out: np.ndarray) -> np.ndarray:
    """The simulator's raw truth now (world frame), flat into ``out`` (25,) in ``RAW_TRUTH``
    order: pad tip [m], R_world_tool row-major (9,), tip velocity [m/s], total pad force [N],
    touched surface index (-1: none), true base pose (x, y [m], yaw [rad]) and twist in
    base_link; returns ``out``."""
    data, world = robot.data, robot.world
    site = world.contact_site_id
    out[0:3] = data.site_xpos[site]
    out[3:12] = data.site_xmat[site]
    out[12:15] = robot.tip_velocity()
    out[15:18] = robot.pad_force_world
    out[18] = robot.pad_surface
    out[19:22] = data.qpos[robot.base_qpos_index]
    out[22:25] = robot.base_velocity_true
    return out

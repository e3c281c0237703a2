"""``SimRobot``: the ``controller.robot.Robot`` protocol on the MuJoCo world.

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
from controller.robot import Command, Feedback
from controller.spatial import rot_z
from sim.arm_servo import SpeedjServo
from sim.base_drive import BaseDrive
from sim.disturbances import Disturbances
from sim.ft_sensor import FtSensor
from sim.world import World

PAD_BODY = "pad_body"


@dataclass(frozen=True, slots=True)
class Truth:
    """Ground truth at one instant (world frame).

    Attributes:
        press_force: contact force on the pad along the true surface normal [N] (0 off contact).
        in_contact: the pad touches a working surface.
        contact_point: the pad tip (contact_point site) [m], (3,).
        surface_normal: true outward normal at the closest surface point, (3,).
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


class SimRobot:
    """A simulated rbKairos + UR5e in a World, with the disturbance profile applied."""

    def __init__(
        self,
        world: World,
        disturbances: Disturbances | None = None,
        control_dt: float = 0.002,
        paced: bool = False,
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
        self.rng_tool = rng_tool
        self.ft = FtSensor(self.disturbances.ft, rng_ft, self.control_dt)
        self.drive = BaseDrive(self.disturbances.base, rng_base, physics_dt)
        limits = joint_limits()
        q0 = self.data.qpos[world.arm_qpos_adr].copy()
        self.servo = SpeedjServo(
            q0, limits.velocity, limits.arm_acceleration, self.disturbances.arm.latency_ticks
        )
        self.odom_pose = self.data.qpos[world.base_qpos_adr].copy()  # odom starts on the truth
        self.base_command = np.zeros(3)
        self.odom_velocity = np.zeros(3)
        self.t = 0.0
        self._wall_start: float | None = None
        self._pad_body = self.model.body(PAD_BODY).id
        self._spin_phase = 0.0

    # --- Robot protocol -----------------------------------------------------------------------

    def read(self) -> Feedback:
        d, w = self.data, self.world
        wrench_true = -d.sensordata[w.ft_force_adr : w.ft_force_adr + 6]
        return Feedback(
            stamp=self.t,
            q_arm=d.qpos[w.arm_qpos_adr].copy(),
            qd_arm=d.qvel[w.arm_qvel_adr].copy(),
            base_pose=self.odom_pose.copy(),
            base_velocity=self.odom_velocity.copy(),
            wrench_sensor=self.ft.read(wrench_true),
        )

    def write(self, command: Command) -> None:
        m, d, w = self.model, self.data, self.world
        self.base_command = np.asarray(command.base_velocity, dtype=float)
        self.servo.command(command.qd_arm)
        qd_arm = self.servo.next_command()
        for _ in range(self.substeps):
            v = self.drive.step(self.base_command)
            yaw = float(d.qpos[w.base_qpos_adr[2]])
            c, s = math.cos(yaw), math.sin(yaw)
            d.ctrl[w.base_actuator_ids] = (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])
            d.ctrl[w.arm_actuator_ids] = self.servo.step(qd_arm, self.physics_dt)
            self._apply_tool_disturbance()
            mujoco.mj_step(m, d)
            self.odom_velocity = self._chassis_velocity() + self.drive.slip_velocity
            oy = float(self.odom_pose[2])
            self.odom_pose[:2] += (rot_z(oy)[:2, :2] @ self.odom_velocity[:2]) * self.physics_dt
            self.odom_pose[2] += self.odom_velocity[2] * self.physics_dt
        self.t += self.control_dt
        if self.paced:
            if self._wall_start is None:
                self._wall_start = time.monotonic() - self.t
            delay = self._wall_start + self.t - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    # --- ground truth -------------------------------------------------------------------------

    def truth(self) -> Truth:
        m, d, w = self.model, self.data, self.world
        tip = d.site_xpos[w.contact_site_id].copy()
        R_tool = d.site_xmat[w.contact_site_id].reshape(3, 3)
        z_tool = R_tool[:, 2]
        f_pad = np.zeros(3)
        surface_index = -1
        force6 = np.zeros(6)
        for i, k in w.pad_contacts():
            if k is None:
                continue
            contact = d.contact[i]
            mujoco.mj_contactForce(m, d, i, force6)
            f_world = contact.frame.reshape(3, 3).T @ force6[:3]
            f_pad += -f_world if contact.geom[0] == w.pad_geom_id else f_world
            surface_index = k
        in_contact = surface_index >= 0
        if not in_contact:
            surface_index = self._nearest_surface(tip)
        if surface_index >= 0:
            _, normal = w.surfaces[surface_index].normal_at(tip)
        else:
            normal = -z_tool
        press = max(float(f_pad @ normal), 0.0) if in_contact else 0.0
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, w.contact_site_id, vel, 0)
        v_lin = vel[3:]
        v_tan = v_lin - normal * float(normal @ v_lin)
        qpos = d.qpos[w.base_qpos_adr]
        base_v = self._chassis_velocity()
        return Truth(
            press_force=press,
            in_contact=in_contact,
            contact_point=tip,
            surface_normal=normal,
            surface_index=surface_index,
            tilt=math.acos(max(-1.0, min(1.0, -float(normal @ z_tool)))),
            tangential_speed=float(np.linalg.norm(v_tan)),
            tangential_velocity_tool=(v_tan @ R_tool)[:2],
            base_velocity=base_v,
            base_pose=qpos.copy(),
        )

    def _chassis_velocity(self) -> np.ndarray:
        """The base's true twist in base_link (v_x, v_y, ω), from the world's state."""
        d, w = self.data, self.world
        qvel = d.qvel[w.base_qvel_adr]
        yaw = float(d.qpos[w.base_qpos_adr[2]])
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array((c * qvel[0] + s * qvel[1], -s * qvel[0] + c * qvel[1], qvel[2]))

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
        proportional to the pressing force (zero off contact)."""
        p = self.disturbances.tool
        xfrc = self.data.xfrc_applied[self._pad_body]
        if p is None or p.spin_rpm == 0.0:
            xfrc[:] = 0.0
            return
        d, w = self.data, self.world
        f_normal = 0.0
        force6 = np.zeros(6)
        for i, k in w.pad_contacts():
            if k is not None:
                mujoco.mj_contactForce(self.model, d, i, force6)
                f_normal += force6[0]
        self._spin_phase += 2.0 * math.pi * p.spin_rpm / 60.0 * self.physics_dt
        R = d.xmat[self._pad_body].reshape(3, 3)
        vib = p.vibration * f_normal * math.sin(self._spin_phase)
        lateral = p.vibration * f_normal * 0.5 * self.rng_tool.normal(0.0, 1.0, 2)
        xfrc[:3] = R @ np.array((lateral[0], lateral[1], vib))
        xfrc[3:] = R @ np.array((0.0, 0.0, -p.spin_friction * f_normal))

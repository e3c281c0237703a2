"""The console's live 3-D scene: the robot drawn from the controller's MJCF, the contact
frame, the tool axis, the contact-force arrow, the surface normal as the controller estimates it,
the operator's base command as an arrow at the base, and the trace of recent contact points
coloured by force.

All poses come from the ControllerState (joint positions, contact pose, contact wrench); the
geometry from the RobotDescription's MJCF, parsed by ``console.mjcf``; the scenario's surfaces
from its scenario TOML, parsed by ``console.surfaces``.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from typing import Any

import numpy as np
import viser

from console import mjcf, surfaces

log = logging.getLogger(__name__)

TRACE_POINTS = 600  # contact points kept in the trace
FORCE_SCALE = 0.005  # arrow length per newton [m/N]
NORMAL_LENGTH = 0.12  # length of the estimated surface-normal arrow [m]
NORMAL_OFFSET = 0.08  # drawn this far beside the contact point (the tool hides it otherwise) [m]
BASE_ARROW_SECONDS = 2.0  # the operator's base command drawn as where it goes in this time [s]
BASE_ARROW_HEIGHT = 0.08  # above the floor [m]
TOOL_AXIS_LENGTH = 0.25  # drawn length of the tool axis behind the contact point [m]
SURFACE_COLOR = (170, 180, 195)


def _rgb(rgba: tuple[float, ...]) -> tuple[int, int, int]:
    return (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))


def force_colors(forces: np.ndarray, setpoint: float) -> np.ndarray:
    """Blue (no force) -> green (at the setpoint) -> red (twice the setpoint), uint8 (N, 3)."""
    s = np.clip(forces / max(2.0 * setpoint, 1e-6), 0.0, 1.0)
    red = np.clip(2 * s - 1, 0, 1)
    blue = np.clip(1 - 2 * s, 0, 1)
    green = 1 - red - blue
    return (np.stack([red, green, blue], axis=1) * 255).astype(np.uint8)


class SceneView:
    """Owns the scene nodes of one viser server.

    Args:
        server: the viser server.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.bodies: list[mjcf.Body] = []
        self._body_frames: list[Any] = []
        self._trace: deque[tuple[float, float, float, float]] = deque(maxlen=TRACE_POINTS)
        self._last_tick = -1
        self.surface_notes: list[str] = []
        self._surface_nodes: list[Any] = []
        scene = server.scene
        scene.add_grid("/ground", width=6.0, height=6.0, cell_size=0.25)
        self.contact = scene.add_frame(
            "/contact", axes_length=0.08, axes_radius=0.004, origin_radius=0.01
        )
        self.tool_axis = scene.add_line_segments(
            "/tool_axis", np.zeros((1, 2, 3)), (255, 140, 0), thickness=0.006
        )
        self.force = _arrow(scene, "/contact_force", (220, 30, 30), 0.006, 0.014, 0.03)
        self.trace = scene.add_point_cloud(
            "/trace", np.zeros((1, 3)), np.zeros((1, 3), dtype=np.uint8), point_size=0.008
        )
        self.normal = _arrow(scene, "/surface_normal", (40, 160, 60), 0.004, 0.01, 0.02)
        self.base_command = _arrow(
            scene, "/operator_base_command", (30, 110, 220), 0.01, 0.025, 0.05
        )

    def set_robot(self, mjcf_text: str) -> None:
        """Draws the robot's primitive geoms from the MJCF (once, on description)."""
        try:
            self.bodies = mjcf.parse_bodies(mjcf_text)
        except Exception as exc:  # a bad description must not take the console down
            log.warning("console view: cannot draw the MJCF: %s", exc)
            self.bodies = []
            return
        scene = self.server.scene
        self._body_frames = []
        for i, body in enumerate(self.bodies):
            frame = scene.add_frame(f"/robot/b{i}_{body.name}", show_axes=False)
            self._body_frames.append(frame)
            for k, g in enumerate(body.geoms):
                name = f"/robot/b{i}_{body.name}/g{k}"
                position = g.T[:3, 3]
                wxyz = mjcf.matrix_wxyz(g.T[:3, :3])
                color = _rgb(g.rgba)
                if g.kind == "box":
                    dims = (2 * g.size[0], 2 * g.size[1], 2 * g.size[2])
                    scene.add_box(name, color, dims, wxyz=wxyz, position=position)
                elif g.kind == "sphere":
                    scene.add_icosphere(
                        name, g.size[0], color, subdivisions=2, wxyz=wxyz, position=position
                    )
                else:
                    scene.add_cylinder(
                        name, g.size[0], 2 * g.size[1], color, wxyz=wxyz, position=position
                    )
                    if g.kind == "capsule":
                        for sign in (-1.0, 1.0):
                            end = g.T[:3, 3] + sign * g.size[1] * g.T[:3, 2]
                            scene.add_icosphere(
                                f"{name}_cap{int(sign)}",
                                g.size[0],
                                color,
                                subdivisions=2,
                                position=end,
                            )

    def set_surfaces(self, scenario_toml: str) -> list[surfaces.Shape]:
        """Draws the scenario's surfaces (once, on description); returns what was drawn.

        What cannot be drawn (a ``mesh`` surface, a malformed table) is logged and kept in
        ``surface_notes``.
        """
        for node in self._surface_nodes:
            node.remove()
        self._surface_nodes = []
        shapes, self.surface_notes = surfaces.parse_scenario(scenario_toml or "")
        for note in self.surface_notes:
            log.info("console view: %s", note)
        scene = self.server.scene
        for shape in shapes:
            node = scene.add_mesh_simple(
                f"/surfaces/s{shape.index}_{shape.kind}",
                shape.vertices,
                shape.faces,
                color=SURFACE_COLOR,
                side="double",
                wxyz=shape.wxyz,
                position=shape.position,
            )
            self._surface_nodes.append(node)
        return shapes

    def clear_trace(self) -> None:
        """Forgets the trace of contact points; the next state counts, even the last."""
        self._trace.clear()
        self._last_tick = -1
        self.trace.points = np.zeros((1, 3), dtype=np.float32)
        self.trace.colors = np.zeros((1, 3), dtype=np.uint8)

    def update(self, state: Any) -> None:
        """Poses the robot and the contact drawings from one ControllerState."""
        if state is None or int(state.tick) == self._last_tick:
            return
        self._last_tick = int(state.tick)
        if self.bodies and len(state.joint_positions) >= 9:
            poses = mjcf.forward(self.bodies, mjcf.state_joint_values(state.joint_positions))
            for frame, T in zip(self._body_frames, poses, strict=True):
                frame.position = T[:3, 3]
                frame.wxyz = mjcf.matrix_wxyz(T[:3, :3])
        p = state.contact_pose.position
        o = state.contact_pose.orientation
        pos = np.array([p.x, p.y, p.z])
        R = mjcf.quat_matrix(o.w, o.x, o.y, o.z)
        self.contact.position = pos
        self.contact.wxyz = np.array([o.w, o.x, o.y, o.z])
        self.tool_axis.points = np.array([[pos - TOOL_AXIS_LENGTH * R[:, 2], pos]])
        f = state.wrench_contact.force
        f_world = R @ np.array([f.x, f.y, f.z])
        self.force.points = np.array([[pos, pos + FORCE_SCALE * f_world]])
        foot = pos + NORMAL_OFFSET * R[:, 1]
        self.normal.points = np.array([[foot, foot + NORMAL_LENGTH * estimated_normal(state, R)]])
        self.base_command.points = base_command_arrow(state)
        self._trace.append((pos[0], pos[1], pos[2], float(state.press_force)))
        data = np.array(self._trace)
        self.trace.points = data[:, :3].astype(np.float32)
        self.trace.colors = force_colors(data[:, 3], float(state.force_setpoint))


def _arrow(
    scene: Any, name: str, color: tuple[int, int, int], shaft: float, head: float, length: float
) -> Any:
    """An arrow node, zero-length until posed: shaft and head radius, head length [m]."""
    return scene.add_arrows(
        name,
        np.zeros((1, 2, 3)),
        color,
        shaft_radius=shaft,
        head_radius=head,
        head_length=length,
    )


def estimated_normal(state: Any, R_contact: np.ndarray) -> np.ndarray:
    """The surface normal as the controller estimates it (odom, unit, pointing out of the
    surface): the tool axis turned by the estimated tilt about the axis of the contact torques,
    the way eq. (8) would turn the tool (``controller.alignment``); −z of the tool when there
    is no torque or no contact."""
    t = state.wrench_contact.torque
    axis = np.array([t.x, t.y, 0.0])
    norm = float(np.linalg.norm(axis))
    tilt = float(state.tilt_estimate)
    z = np.array([0.0, 0.0, 1.0])
    if norm > 1e-9 and math.isfinite(tilt) and tilt > 0.0:
        k = axis / norm
        # Rodrigues: z turned by the tilt about k (k ⟂ z).
        z = z * math.cos(tilt) + np.cross(k, z) * math.sin(tilt)
    return -(R_contact @ z)


def base_command_arrow(state: Any) -> np.ndarray:
    """The operator's base command as an arrow (1, 2, 3) in odom from the base: where the
    base would be after ``BASE_ARROW_SECONDS`` at that velocity (zero-length when still)."""
    q = state.joint_positions
    if len(q) < 3:
        return np.zeros((1, 2, 3))
    x, y, yaw = float(q[0]), float(q[1]), float(q[2])
    v = state.operator_base_command.linear
    c, s = math.cos(yaw), math.sin(yaw)
    dx = (c * v.x - s * v.y) * BASE_ARROW_SECONDS
    dy = (s * v.x + c * v.y) * BASE_ARROW_SECONDS
    start = np.array([x, y, BASE_ARROW_HEIGHT])
    return np.array([[start, start + np.array([dx, dy, 0.0])]])

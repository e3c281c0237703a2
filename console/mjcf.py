"""A small reader of the controller's MJCF for drawing: the body tree, its joints and its
primitive geoms (box, cylinder, capsule, sphere), and forward kinematics from joint values.

Only what drawing needs: ``pos``/``quat``/``euler`` of bodies and geoms (radians, MuJoCo's
default ``xyz`` Euler sequence), ``fromto`` of capsules and cylinders, hinge and slide joints.
Joints not given a value (the pad's compression) sit at 0.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

# The state's joint_positions order (docs/protocol.md): base x, y, yaw, six arm joints.
STATE_JOINTS = (
    "base_x",
    "base_y",
    "base_yaw",
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@dataclass(frozen=True, slots=True)
class Geom:
    """One drawable primitive, posed in its body frame.

    Attributes:
        kind: ``box``, ``cylinder``, ``capsule`` or ``sphere``.
        size: box half sizes (3); cylinder/capsule (radius, half length); sphere (radius,).
        T: 4x4 pose in the body frame (cylinders and capsules along local z).
        rgba: colour, 0-1.
    """

    kind: str
    size: tuple[float, ...]
    T: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass
class Body:
    """One body of the tree.

    Attributes:
        name: body name (``body<i>`` when unnamed).
        parent: index of the parent body, -1 for a child of the world.
        T_parent: 4x4 pose in the parent's frame at zero joint values.
        joints: (name, type, axis) of the joints, applied in order.
        geoms: drawable geoms.
    """

    name: str
    parent: int
    T_parent: np.ndarray
    joints: list[tuple[str, str, np.ndarray]] = field(default_factory=list)
    geoms: list[Geom] = field(default_factory=list)


def quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z), normalised first."""
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation matrix (viser's convention)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s)
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s)
    return np.array(q)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / (np.linalg.norm(axis) or 1.0)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _floats(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else default


def _pose(el: ET.Element) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = _floats(el.get("pos"), (0.0, 0.0, 0.0))
    if el.get("quat"):
        T[:3, :3] = quat_matrix(*_floats(el.get("quat"), (1.0, 0.0, 0.0, 0.0)))
    elif el.get("euler"):
        ex, ey, ez = _floats(el.get("euler"), (0.0, 0.0, 0.0))
        T[:3, :3] = (
            _axis_angle(np.array([1.0, 0, 0]), ex)
            @ _axis_angle(np.array([0, 1.0, 0]), ey)
            @ _axis_angle(np.array([0, 0, 1.0]), ez)
        )
    return T


def _geom(el: ET.Element) -> Geom | None:
    kind = el.get("type", "sphere")
    if kind not in ("box", "cylinder", "capsule", "sphere"):
        return None
    size = _floats(el.get("size"), (0.01, 0.01, 0.01))
    rgba = _floats(el.get("rgba"), (0.6, 0.6, 0.6, 1.0))
    T = _pose(el)
    if el.get("fromto") and kind in ("cylinder", "capsule"):
        f = np.array(_floats(el.get("fromto"), (0.0,) * 6))
        a, b = f[:3], f[3:]
        d = b - a
        length = float(np.linalg.norm(d)) or 1e-6
        z = d / length
        x = np.cross(z, [0.0, 0.0, 1.0] if abs(z[2]) < 0.9 else [1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = (a + b) / 2
        size = (size[0], length / 2)
    if len(rgba) == 3:
        color = (rgba[0], rgba[1], rgba[2], 1.0)
    else:
        color = (rgba[0], rgba[1], rgba[2], rgba[3])
    return Geom(kind, tuple(size), T, color)


def parse_bodies(xml_text: str) -> list[Body]:
    """The bodies of an MJCF's ``worldbody`` in depth-first order (parents first).

    Raises:
        ValueError: not MJCF XML (no ``worldbody``).
    """
    root = ET.fromstring(xml_text)
    world = root.find("worldbody")
    if world is None:
        raise ValueError("MJCF without a <worldbody>")
    bodies: list[Body] = []

    def walk(el: ET.Element, parent: int) -> None:
        for child in el.findall("body"):
            body = Body(child.get("name", f"body{len(bodies)}"), parent, _pose(child))
            for j in child.findall("joint"):
                jtype = j.get("type", "hinge")
                axis = np.array(_floats(j.get("axis"), (0.0, 0.0, 1.0)))
                body.joints.append((j.get("name", ""), jtype, axis))
            body.geoms = [g for g in (_geom(e) for e in child.findall("geom")) if g is not None]
            bodies.append(body)
            walk(child, len(bodies) - 1)

    walk(world, -1)
    return bodies


def forward(bodies: list[Body], q: dict[str, float]) -> list[np.ndarray]:
    """World poses (4x4) of every body for joint values ``q`` (name -> rad or m)."""
    poses: list[np.ndarray] = []
    for body in bodies:
        T = body.T_parent.copy() if body.parent < 0 else poses[body.parent] @ body.T_parent
        for name, jtype, axis in body.joints:
            value = q.get(name, 0.0)
            J = np.eye(4)
            if jtype == "slide":
                J[:3, 3] = axis * value
            elif jtype == "hinge":
                J[:3, :3] = _axis_angle(axis, value)
            T = T @ J
        poses.append(T)
    return poses


def state_joint_values(joint_positions: list[float] | np.ndarray) -> dict[str, float]:
    """Joint name -> value of a ControllerState's 9 ``joint_positions``."""
    return {n: float(v) for n, v in zip(STATE_JOINTS, joint_positions, strict=False)}

"""The robot description: one MJCF file, and the names and facts read from it.

Every other package reads the robot from here (pinocchio, MuJoCo, the console's drawing), so
nothing re-types link lengths, limits or tool data.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MJCF_PATH = Path(__file__).with_name("rbkairos_ur5e.xml")

BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
BASE_FRAME = "base_link"  # REP-105 mobile base frame
ARM_BASE_FRAME = "base"  # the UR's own base frame (UR driver name)
FLANGE_FRAME = "tool0"  # the UR's flange frame; the wrist F/T sensor's frame
CONTACT_FRAME = "contact_point"  # the brush pad's tip: the task frame
TOOL_BODY = "tool"  # everything past the flange, as the F/T sensor sees it
PAD_GEOM = "pad"
PAD_JOINT = "pad_compression"  # the brush's compliance: simulated, locked for kinematics
FT_FORCE_SENSOR = "ft_force"
FT_TORQUE_SENSOR = "ft_torque"
# The UR5e's built-in wrist F/T sensor measures forces up to 50 N per axis (Universal Robots,
# "UR5e Technical specifications", Force/Torque sensor: force x-y-z, range 50 N, precision
# 3.5 N, accuracy 4.0 N). A reading beyond it is not a measurement, so no force limit or
# setpoint may lie beyond it.
FT_FORCE_RANGE = 50.0  # [N]

NQ = len(BASE_JOINTS) + len(ARM_JOINTS)  # 9


@dataclass(frozen=True, slots=True)
class ToolInertial:
    """Mass properties of everything past the flange (what the F/T sensor carries).

    Attributes:
        mass: [kg]
        com_tool0: centre of mass in the tool0 frame [m], shape (3,).
        contact_tool0: contact point (pad tip) in the tool0 frame [m], shape (3,).
        pad_radius: radius of the dome pad [m].
        pad_stiffness: stiffness of the pad's compliance along the tool axis [N/m] (0: rigid).
        pad_travel: how far the pad can compress [m].
    """

    mass: float
    com_tool0: np.ndarray
    contact_tool0: np.ndarray
    pad_radius: float
    pad_stiffness: float = 0.0
    pad_travel: float = 0.0
    # com_tool0 and contact_tool0 as plain floats, for the per-tick wrench chain.
    com_xyz: tuple[float, float, float] = field(init=False, repr=False, compare=False)
    contact_xyz: tuple[float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "com_xyz", tuple(np.asarray(self.com_tool0, float).tolist()))
        contact = tuple(np.asarray(self.contact_tool0, float).tolist())
        object.__setattr__(self, "contact_xyz", contact)


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Arm joint limits read from the description (order of ARM_JOINTS).

    Attributes:
        lower, upper: position limits [rad], shape (6,).
        velocity: speed limits [rad/s], shape (6,).
        base_velocity: base speed limits (x, y [m/s], yaw [rad/s]), shape (3,).
        arm_acceleration: joint acceleration limit of the arm's velocity servo [rad/s^2].
        base_acceleration: base acceleration limit [m/s^2].
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    base_velocity: np.ndarray
    arm_acceleration: float
    base_acceleration: float


def _floats(text: str | None) -> np.ndarray:
    return np.array([float(v) for v in (text or "").split()])


@functools.cache
def _tree(path: Path) -> ET.Element:
    return ET.parse(path).getroot()


def _numeric(path: Path, name: str) -> float:
    for node in _tree(path).iter("numeric"):
        if node.get("name") == name:
            return float(_floats(node.get("data"))[0])
    raise KeyError(f"{path.name} has no <numeric name={name!r}>")


def _body(path: Path, name: str) -> ET.Element:
    for node in _tree(path).iter("body"):
        if node.get("name") == name:
            return node
    raise KeyError(f"{path.name} has no body {name!r}")


@functools.cache
def tool_inertial(path: Path = MJCF_PATH) -> ToolInertial:
    """The tool's mass, centre of mass and contact point, read from an MJCF (default: ours)."""
    tool = _body(Path(path), TOOL_BODY)
    # Every body past the flange, each with an explicit <inertial>; positions in tool0.
    mass, moment = 0.0, np.zeros(3)

    def walk(body: ET.Element, offset: np.ndarray) -> None:
        nonlocal mass, moment
        inertial = body.find("inertial")
        if inertial is None:
            raise ValueError(f"body {body.get('name')!r} past the flange needs an <inertial>")
        if body.get("quat") or body.get("euler"):
            raise ValueError(f"body {body.get('name')!r}: rotated tool bodies are not supported")
        m = float(inertial.get("mass", "0"))
        mass += m
        moment = moment + m * (offset + _floats(inertial.get("pos")))
        for child in body.findall("body"):
            walk(child, offset + _floats(child.get("pos", "0 0 0")))

    walk(tool, np.zeros(3))
    contact = next(s for s in tool.iter("site") if s.get("name") == CONTACT_FRAME)
    pad = next(g for g in tool.iter("geom") if g.get("name") == PAD_GEOM)
    joint = next((j for j in tool.iter("joint") if j.get("name") == PAD_JOINT), None)
    stiffness = float(joint.get("stiffness", "0")) if joint is not None else 0.0
    travel = -float(_floats(joint.get("range"))[0]) if joint is not None else 0.0
    return ToolInertial(
        mass=mass,
        com_tool0=moment / mass,
        contact_tool0=_floats(contact.get("pos")),
        pad_radius=float(_floats(pad.get("size"))[0]),
        pad_stiffness=stiffness,
        pad_travel=travel,
    )


@functools.cache
def joint_limits(path: Path = MJCF_PATH) -> JointLimits:
    """Arm and base limits, read from an MJCF (default: ours)."""
    path = Path(path)
    lower, upper = [], []
    joints = {j.get("name"): j for j in _tree(path).iter("joint")}
    for name in ARM_JOINTS:
        lo, hi = _floats(joints[name].get("range"))
        lower.append(lo)
        upper.append(hi)
    return JointLimits(
        lower=np.array(lower),
        upper=np.array(upper),
        velocity=np.array([_numeric(path, f"velocity_limit/{n}") for n in ARM_JOINTS]),
        base_velocity=np.array([_numeric(path, f"velocity_limit/{n}") for n in BASE_JOINTS]),
        arm_acceleration=_numeric(path, "acceleration_limit/arm"),
        base_acceleration=_numeric(path, "acceleration_limit/base"),
    )

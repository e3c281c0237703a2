"""The dexterity assistant: how close the arm is to its workspace edge, and where the base
should go to give it room again.

The UR's shoulder-lift, elbow and wrist-1 axes are parallel, so the distance from the shoulder
(the shoulder-lift origin, on the shoulder-pan axis) to the wrist (the wrist-1 origin) depends on
the elbow angle alone: ``d² = a² + b² + 2ab cos q_elbow`` with the upper-arm and forearm lengths
``a``, ``b`` read from the robot description (``RobotModel.arm_reach``). Its reach ratio
``d / (a + b)`` is 1 with the arm straight (stretched) and near 0 with the arm folded.

The suggestion is a planar direction in base_link: the horizontal direction from the shoulder to
the contact point when the arm is stretched (the base should come closer), its opposite when
folded (the base should back off), nothing in between. Its magnitude in [0, 1] ramps from the
band's edge to the end of the range and is scaled by how horizontal the shoulder-to-contact line
is (base motion does not help an arm stretched straight down).

``assist_base_command`` blends the suggestion into the operator's base command before it is
shaped; it only acts while the operator drives the base, so the base never moves by itself.

``keep_tool_reach`` is the tool's side of the base shaping's reach step (``controller.base_shaping``
step 2b, an addition of ours): in contact, the part of the tool's tangential command that would
stretch the arm toward its straight pose faster than the room left allows (reach margin −
``base.reach_floor``, over ``base.reach_time``) is taken out; the rest of the command, along the
workspace's edge or back into it, is kept. A straight arm cannot follow the surface's normal (its
last singular direction is the one the tool presses along), and an operator holding the tool's
stick, or a raster wider than the arm's room, would otherwise pull the arm straight and the tool
off the surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.errors import ParameterError

_MIN_HORIZONTAL = 1e-3  # [m] shoulder-to-contact horizontal distance below which no direction
_OPERATOR_DRIVING = 1e-3  # [m/s] operator base speed above which the operator drives the base
_E_ELBOW = np.eye(6)[2]  # the elbow among the arm's joints
_STRETCH_EPS = 1e-6  # [m/s] stretching rate within which a tool command passes (rounding)


@dataclass(frozen=True, slots=True)
class DexterityParams:
    """Attributes:
    every: compute the assistant every this many control ticks (it is held in between) [-].
    stretched_ratio: reach ratio above which the arm counts as stretched [-].
    folded_ratio: reach ratio below which the arm counts as folded [-].
    assist: share of the suggestion blended into the operator's base command, 0 = off [-].
    assist_speed: base speed added at full assist and full magnitude [m/s].
    keep_tool_reach: in contact, cut the tool's tangential command where it would stretch the
        arm past ``base.reach_floor`` (``keep_tool_reach``).
    """

    every: int = 10
    stretched_ratio: float = 0.9
    folded_ratio: float = 0.35
    assist: float = 0.0
    assist_speed: float = 0.05
    keep_tool_reach: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or not 1 <= self.every <= 500:
            raise ParameterError(f"dexterity.every = {self.every}: allowed 1 ... 500 ticks")
        checks = {
            "stretched_ratio": (0.5, 0.99),
            "folded_ratio": (0.05, 0.8),
            "assist": (0.0, 1.0),
            "assist_speed": (0.0, 0.2),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"dexterity.{name} = {v}: allowed [{lo}, {hi}]")
        if not isinstance(self.keep_tool_reach, bool):
            raise ParameterError(
                f"dexterity.keep_tool_reach = {self.keep_tool_reach!r} must be true or false"
            )
        if self.folded_ratio >= self.stretched_ratio:
            raise ParameterError(
                f"dexterity.folded_ratio = {self.folded_ratio} must stay below"
                f" dexterity.stretched_ratio = {self.stretched_ratio}"
            )


class ArmReach(NamedTuple):
    """The arm's planar chain, read from the description.

    Attributes:
        shoulder_base: the shoulder-lift origin in base_link [m], (3,) (fixed: it lies on the
            shoulder-pan axis).
        upper_arm: shoulder-lift to elbow [m].
        forearm: elbow to wrist-1 [m].
    """

    shoulder_base: np.ndarray
    upper_arm: float
    forearm: float

    @property
    def max_reach(self) -> float:
        """Shoulder-to-wrist distance with the arm straight [m]."""
        return self.upper_arm + self.forearm


class Dexterity(NamedTuple):
    """The assistant's figures at one configuration.

    Attributes:
        reach_margin: max reach − shoulder-to-wrist distance [m] (0: straight arm).
        reach_ratio: shoulder-to-wrist distance / max reach [-].
        joint_limit_margin: the smallest distance of an arm joint to its limit [rad].
        direction: suggested base direction (x, y) in base_link, unit or zero, (2,).
        magnitude: how much the suggestion matters, [0, 1] (0 in the comfortable band).
        stretch_row: how fast a base command (v_x, v_y, ω) stretches the arm, the contact held
            still: the rate of the shoulder-to-contact distance per unit of each [m/s per m/s,
            m/s per rad/s] (``controller.base_shaping``'s reach scaling).
        twist_stretch: how fast each part of the tool's twist (v_x, v_y, v_z, φ̇_x, φ̇_y, φ̇_z),
            tool frame, stretches the arm, the base still: the rate of the shoulder-to-wrist
            distance per unit of each [m/s per m/s, m/s per rad/s] (``keep_tool_reach``).
    """

    reach_margin: float
    reach_ratio: float
    joint_limit_margin: float
    direction: np.ndarray
    magnitude: float
    stretch_row: tuple[float, float, float] = (0.0, 0.0, 0.0)
    twist_stretch: tuple[float, ...] = (0.0,) * 6

    @staticmethod
    def unknown() -> Dexterity:
        """Before the first computation (and while stopped): margins NaN, no suggestion."""
        nan = float("nan")
        return Dexterity(nan, nan, nan, np.zeros(2), 0.0)


def shoulder_to_wrist(reach: ArmReach, q_elbow: float) -> float:
    """Shoulder-to-wrist distance at elbow angle ``q_elbow`` [rad] (0: straight) [m]."""
    a, b = reach.upper_arm, reach.forearm
    return math.sqrt(max(a * a + b * b + 2.0 * a * b * math.cos(q_elbow), 0.0))


def dexterity(
    reach: ArmReach,
    q: np.ndarray,
    p_odom_contact: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    params: DexterityParams,
    J_tool: np.ndarray | None = None,
) -> Dexterity:
    """The assistant's figures and suggestion.

    Args:
        reach: the arm's chain (``RobotModel.arm_reach``).
        q: whole-body configuration [x, y, yaw, q_arm] (9,).
        p_odom_contact: contact point in odom [m], (3,).
        lower, upper: arm joint limits [rad], (6,).
        params: the assistant's parameters.
        J_tool: the contact twist's Jacobian, tool-frame rows (6, 9), for
            ``Dexterity.twist_stretch``; None leaves it zero.
    """
    # Plain floats: a handful of scalars is cheaper in Python than in small numpy calls.
    x, y, yaw, *q_arm = q.tolist()
    d = shoulder_to_wrist(reach, q_arm[2])
    ratio = d / reach.max_reach
    joint_margin = min(
        min(qi - lo, hi - qi)
        for qi, lo, hi in zip(q_arm, lower.tolist(), upper.tolist(), strict=True)
    )
    # Contact point relative to the shoulder, base_link axes.
    px, py, pz = p_odom_contact.tolist()
    sx, sy, sz = reach.shoulder_base.tolist()
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - x, py - y
    rel_x = c * dx + s * dy - sx
    rel_y = -s * dx + c * dy - sy
    rel_z = pz - sz
    horizontal = math.hypot(rel_x, rel_y)
    magnitude, sign = 0.0, 0.0
    if ratio > params.stretched_ratio:
        magnitude = (ratio - params.stretched_ratio) / (1.0 - params.stretched_ratio)
        sign = 1.0
    elif ratio < params.folded_ratio:
        r_min = abs(reach.upper_arm - reach.forearm) / reach.max_reach
        magnitude = (params.folded_ratio - ratio) / max(params.folded_ratio - r_min, 1e-6)
        sign = -1.0
    direction = np.zeros(2)
    if magnitude > 0.0 and horizontal > _MIN_HORIZONTAL:
        direction = np.array((sign * rel_x / horizontal, sign * rel_y / horizontal))
        magnitude = min(magnitude, 1.0) * horizontal / math.hypot(horizontal, rel_z)
    else:
        magnitude = 0.0
    # The contact, still in the world, moves in base_link at −v − ω ẑ × p (p: it from the base's
    # origin), and the distance along rel grows at rel̂ · that.
    dist = math.sqrt(rel_x * rel_x + rel_y * rel_y + rel_z * rel_z)
    stretch = (0.0, 0.0, 0.0)
    if dist > _MIN_HORIZONTAL:
        p_x, p_y = rel_x + sx, rel_y + sy
        stretch = (-rel_x / dist, -rel_y / dist, (rel_x * p_y - rel_y * p_x) / dist)
    twist_stretch = (0.0,) * 6
    if J_tool is not None and d > 0.0:
        # d depends on the elbow alone: ḋ = (∂d/∂q_elbow) q̇_elbow, and with the base still the
        # arm's rates are J_arm⁻¹ times the twist, so q̇_elbow is the elbow's row of J_arm⁻¹
        # (J_armᵀ g = e_elbow) times it. Near the straight arm the row grows as ∂d/∂q falls.
        dd = -reach.upper_arm * reach.forearm * math.sin(q_arm[2]) / d
        try:
            g = np.linalg.solve(J_tool[:, 3:].T, _E_ELBOW)
        except np.linalg.LinAlgError:  # exactly singular: no figure this time
            g = None
        if g is not None and np.all(np.isfinite(g)):
            twist_stretch = tuple((dd * g).tolist())
    return Dexterity(
        reach.max_reach - d, ratio, joint_margin, direction, magnitude, stretch, twist_stretch
    )


def keep_tool_reach(
    twist: tuple[float, float, float, float, float],
    dex: Dexterity,
    reach_floor: float,
    reach_time: float,
    max_speed: float,
) -> tuple[float, float, bool]:
    """The tool's tangential command with the part that would stretch the arm faster than
    (reach margin − ``reach_floor``) / ``reach_time`` taken out, the rest kept.

    ``twist`` is this tick's (v_x, v_y, v_z [m/s], φ̇_x, φ̇_y [rad/s]), tool frame (φ̇_z is held):
    on a curved surface the turning the alignment follows it with may stretch the arm more than
    the sliding does. Only v_x, v_y are changed (the force and the alignment are left whole),
    and by at most what turns the sliding back into the workspace at ``max_speed``. Returns
    (v_x, v_y, whether it cut). Unchanged while the margin is not known."""
    v_x, v_y, v_z, w_x, w_y = twist
    k = dex.twist_stretch
    margin = dex.reach_margin
    n2 = k[0] * k[0] + k[1] * k[1]
    if not math.isfinite(margin) or n2 < 1e-12:
        return v_x, v_y, False
    others = k[2] * v_z + k[3] * w_x + k[4] * w_y
    sliding = k[0] * v_x + k[1] * v_y
    allowed = max(margin - reach_floor, 0.0) / reach_time
    if sliding + others <= allowed + _STRETCH_EPS:
        return v_x, v_y, False
    target = max(allowed - others, -max_speed * math.sqrt(n2))
    if target >= sliding:
        return v_x, v_y, False
    excess = (sliding - target) / n2
    return v_x - excess * k[0], v_y - excess * k[1], True


def assist_base_command(
    operator_base: np.ndarray, dex: Dexterity, params: DexterityParams
) -> np.ndarray:
    """The operator's base command (v_x, v_y [m/s], ω [rad/s]) with the suggestion blended in:
    ``+ assist · magnitude · assist_speed · direction`` on the linear part.

    Unchanged (the same array) when assist is 0, there is no suggestion, or the operator is not
    driving the base (so the assist never moves the base by itself).
    """
    gain = params.assist * dex.magnitude * params.assist_speed
    if gain <= 0.0 or math.hypot(operator_base[0], operator_base[1]) <= _OPERATOR_DRIVING:
        return operator_base
    out = np.array(operator_base, dtype=float)
    out[:2] += gain * dex.direction
    return out

"""What the surface tracker carries from tick to tick, and what one tick returns."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller.bias_observer import BiasObserverState
from controller.curvature import CurvatureState
from controller.dexterity import Dexterity
from controller.edge_hold import NO_HOLD, EdgeHold
from controller.kinematic_tilt import NO_KINEMATIC_TILT, KinematicTilt
from controller.modes import Mode, ModeState
from controller.normal_map import NormalMap
from controller.robot_io import Command, OperatorInput
from controller.trajectory import Trajectory


def _frozen_zeros(n: int) -> np.ndarray:
    a = np.zeros(n)
    a.flags.writeable = False
    return a


_NO_DIRECTION = _frozen_zeros(2)


class TrackerState(NamedTuple):
    """Everything the law carries from one tick to the next.

    Immutable (a tuple: a tick builds the next state, ``_replace`` changes fields); the default
    arrays are shared and read-only. A named tuple rather than a frozen dataclass: one is built
    per tick, and a frozen dataclass sets each of its fields through ``object.__setattr__``.
    ``SurfaceTracker.step`` builds it (and ``Diagnostics``) positionally: a new field goes at
    the end, or into step's constructor call in its place."""

    modes: ModeState = ModeState()
    z_dot: float = 0.0  # admittance velocity along tool z [m/s]
    press_filtered: float = 0.0  # low-passed pressing force [N]
    axial_speed: float = 0.0  # last commanded tool-z speed [m/s]
    # Contact torques τ_x, τ_y [N·m] after the first and the second low-pass stage.
    torque_xy: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    tool_xy: np.ndarray = _frozen_zeros(2)  # last tangential cmd [m/s]
    base_cmd: np.ndarray = _frozen_zeros(3)  # last shaped base cmd
    qd_arm: np.ndarray = _frozen_zeros(6)  # last arm command
    bias: np.ndarray = _frozen_zeros(6)  # F/T bias from tare
    operator: OperatorInput = OperatorInput(_frozen_zeros(2), _frozen_zeros(3), -1e9, -1)
    operator_refused: int = 0
    trajectory: Trajectory | None = None
    traj_time: float = 0.0  # trajectory time [s]
    traj_rate: float = 0.0  # 0..1, trajectory time per real time (ramps for pauses)
    p_ref: np.ndarray | None = None  # odometry-feedback reference of the contact point, odom
    dexterity: Dexterity = Dexterity.unknown()  # held between updates
    dexterity_due: int = 0  # ticks until the dexterity assistant is computed again
    curvature: CurvatureState = CurvatureState()  # the alignment's curvature feed-forward
    drift: BiasObserverState = BiasObserverState()  # the F/T lateral force drift observer
    edge: EdgeHold = NO_HOLD  # the alignment's hold over an edge
    # The normals felt so far (made at the first contact; updated in place, see its module).
    normal_map: NormalMap | None = None
    kinematic: KinematicTilt = NO_KINEMATIC_TILT  # the centre's filtered velocity, tool frame


class Diagnostics(NamedTuple):
    """Why the command is what it is (paper quantities and the flags of every limit that acted)."""

    press_force: float  # measured pressing force [N]
    force_error: float  # setpoint − measured [N]
    wrench_contact: np.ndarray  # (6,) external wrench at the contact point, contact frame
    tilt_estimate: float  # tilt from the filtered contact torques (dome model) [rad]
    tool_twist: np.ndarray  # (6,) commanded contact twist in the tool frame
    lambda_: float  # DLS damping λ
    sigma_min: float
    manipulability: float  # |det J_arm|
    base_normal_scale: float  # factor of eqs. (13)-(14)
    induced_normal_speed: float  # ż the operator's base command would induce [m/s]
    arm_speed_scale: float
    alignment_gain: float
    trajectory_progress: float
    flags: frozenset[str]
    # The dexterity assistant (``controller.dexterity``), computed every few ticks.
    reach_margin: float = float("nan")  # max reach − shoulder-to-wrist distance [m]
    joint_limit_margin: float = float("nan")  # smallest arm joint distance to a limit [rad]
    dexterity_direction: np.ndarray = _NO_DIRECTION  # suggested base direction, base_link (2,)
    dexterity_magnitude: float = 0.0  # [0, 1]
    # The F/T lateral force drift observed in contact (``controller.bias_observer``), contact
    # frame (b_x, b_y) [N], already taken out of the contact torques.
    force_drift: tuple[float, float] = (0.0, 0.0)


class StepResult(NamedTuple):
    command: Command
    mode: Mode
    fault: str
    events: tuple[str, ...]
    diagnostics: Diagnostics

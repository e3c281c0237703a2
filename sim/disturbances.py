"""The disturbance profile of the simulated robot: every imperfection, its figure and its source.

Defaults are the documented profile (docs/scenarios.md repeats them); a scenario may switch each
off or change it, never silently.

Sources:
- UR5e built-in F/T sensor, UR's UR5e specification sheet: force range 50 N, precision 3.5 N,
  accuracy 4.0 N; torque range 10 N·m, precision 0.2 N·m, accuracy 0.3 N·m. A UR forum
  measurement on an older UR5's internal estimate saw a 3.6 N standard deviation over 30 s of
  static load. Read here: precision as the ±2σ band of the noise (σ = 1.75 N, 0.1 N·m),
  accuracy as the bound of an unknown constant bias per axis (uniform in ±4.0 N, ±0.3 N·m)
  that taring removes, plus a slow drift.
- Robotnik base driver (ROS 2): limits 1.5 m/s, 3 m/s²; mecanum bases lag their velocity
  reference (the paper's Fig. 3 shows the odometry trailing a square reference by ~0.1-0.2 s).
- Mecanum rollers: vibration that grows with speed; wheel slip makes odometry drift from ground
  truth (a few percent of distance is typical of mecanum platforms).
- UR e-Series speedj: internal servo on the integrated reference at 500 Hz, one cycle of latency
  (a command answering the state of cycle k acts from cycle k + 1).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.errors import SimError


class DisturbanceError(SimError, ValueError):
    """A disturbance parameter is out of range."""


def _check(owner: str, obj: object, ranges: dict[str, tuple[float, float]]) -> None:
    for name, (lo, hi) in ranges.items():
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not (lo <= v <= hi):
            raise DisturbanceError(
                f"disturbances.{owner}.{name} = {v!r} is not allowed: must be in [{lo}, {hi}]"
            )


@dataclass(frozen=True, slots=True)
class FtSensorProfile:
    """Attributes:
    noise_force: white noise σ per force axis [N].
    noise_torque: white noise σ per torque axis [N·m].
    bias_force: bound of the constant per-axis bias [N].
    bias_torque: bound of the constant per-axis bias [N·m].
    drift_force: random-walk drift of the bias [N/√s].
    bandwidth_hz: first-order bandwidth of the reading [Hz].
    """

    noise_force: float = 1.75
    noise_torque: float = 0.1
    bias_force: float = 4.0
    bias_torque: float = 0.3
    drift_force: float = 0.02
    bandwidth_hz: float = 100.0

    def __post_init__(self) -> None:
        _check(
            "ft",
            self,
            {
                "noise_force": (0.0, 20.0),
                "noise_torque": (0.0, 2.0),
                "bias_force": (0.0, 20.0),
                "bias_torque": (0.0, 2.0),
                "drift_force": (0.0, 1.0),
                "bandwidth_hz": (1.0, 1000.0),
            },
        )


@dataclass(frozen=True, slots=True)
class BaseProfile:
    """Attributes:
    lag: first-order time constant of the drive's velocity tracking [s].
    acceleration_limit: the drive's own acceleration limit [m/s²] (yaw: rad/s², same figure).
    vibration: roller vibration σ per m/s of speed [m/s per m/s].
    vibration_hz: dominant roller vibration frequency [Hz].
    slip: fraction of commanded motion lost to slip (odometry does not see it) [-].
    slip_noise: random variation of the slip fraction [-].
    floor_unevenness: amplitude of the floor-induced sway of the base [m].
    """

    lag: float = 0.15
    acceleration_limit: float = 1.0
    vibration: float = 0.03
    vibration_hz: float = 12.0
    slip: float = 0.02
    slip_noise: float = 0.01
    floor_unevenness: float = 0.0

    def __post_init__(self) -> None:
        _check(
            "base",
            self,
            {
                "lag": (0.0, 2.0),
                "acceleration_limit": (0.01, 20.0),
                "vibration": (0.0, 1.0),
                "vibration_hz": (0.1, 200.0),
                "slip": (0.0, 0.3),
                "slip_noise": (0.0, 0.2),
                "floor_unevenness": (0.0, 0.05),
            },
        )


@dataclass(frozen=True, slots=True)
class ArmProfile:
    """Attributes:
    latency_ticks: control periods between the reading a speedj command answers and the
        command's effect [-] (a headless run's world steps with the previous period's command,
        which is one of them: there, 0 acts as 1).
    """

    latency_ticks: int = 1

    def __post_init__(self) -> None:
        _check("arm", self, {"latency_ticks": (0, 50)})


@dataclass(frozen=True, slots=True)
class ToolProfile:
    """Attributes:
    spin_rpm: spindle speed [rev/min]; 0 stops the brush.
    spin_friction: brush friction torque about the tool axis per N of pressing [N·m/N].
    vibration: brush vibration force amplitude per N of pressing [N/N].
    """

    spin_rpm: float = 1500.0
    spin_friction: float = 0.01
    vibration: float = 0.04

    def __post_init__(self) -> None:
        _check(
            "tool",
            self,
            {"spin_rpm": (0.0, 20000.0), "spin_friction": (0.0, 0.2), "vibration": (0.0, 1.0)},
        )


@dataclass(frozen=True, slots=True)
class Disturbances:
    """The whole profile; ``Disturbances.none()`` is the ideal robot."""

    ft: FtSensorProfile | None = FtSensorProfile()
    base: BaseProfile | None = BaseProfile()
    arm: ArmProfile = ArmProfile()
    tool: ToolProfile | None = ToolProfile()
    seed: int = 0

    @staticmethod
    def none(seed: int = 0) -> Disturbances:
        return Disturbances(
            ft=None, base=None, arm=ArmProfile(latency_ticks=0), tool=None, seed=seed
        )

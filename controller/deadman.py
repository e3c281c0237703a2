"""The deadman's stop: how the commands come to zero when the operator lets go, and how long
that may take.

The operator's input is *halted* when it is stale (older than ``operator_timeout``: the console
or the link is gone, or the lease was lost and the service refuses the console's input) or when
the operator released the deadman (``OperatorInput.enabled`` False). Then the base and the
tool's tangential command decelerate to zero at the fixed ``stop`` deceleration, never through
the comfort limits (``base.acceleration_limit``, ``tool_acceleration``), which may be tuned as
low as a smooth ride wants: at 0.01 m/s² a 1.5 m/s command would take 150 s to stop.

The stop is bounded: every maximum speed over its stop deceleration, plus two control periods,
is at most ``STOP_WITHIN``. ``ControllerParams`` refuses a
parameter set that breaks that (``stop_time_problems``), so for every accepted set the base and
tool commands are zero within ``operator_timeout + STOP_WITHIN`` of the operator's last sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controller.errors import ParameterError

STOP_WITHIN = 0.5  # [s] the deadman's stop, from the first stale tick to a zero command

# Allowed stop decelerations. The lower bounds keep the stop short whatever the speed bounds;
# the upper ones stay within what a mobile base and the UR's joints follow without a jolt.
DECELERATION_RANGE = (0.5, 5.0)  # [m/s²]
YAW_DECELERATION_RANGE = (0.5, 10.0)  # [rad/s²]


@dataclass(frozen=True, slots=True)
class StopParams:
    """The deadman's stop (set at start only, ``controller.params.START_ONLY``).

    Attributes:
        deceleration: of the base's v_x, v_y and of the tool's tangential command [m/s²].
        yaw_deceleration: of the base's ω [rad/s²].
    """

    deceleration: float = 1.0
    yaw_deceleration: float = 2.0

    def __post_init__(self) -> None:
        for name, (lo, hi), unit in (
            ("deceleration", DECELERATION_RANGE, "m/s²"),
            ("yaw_deceleration", YAW_DECELERATION_RANGE, "rad/s²"),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"stop.{name} = {v} {unit}: allowed [{lo}, {hi}]")

    @property
    def base(self) -> tuple[float, float, float]:
        """The base's stop deceleration per DOF (m/s², m/s², rad/s²)."""
        return (self.deceleration, self.deceleration, self.yaw_deceleration)


def stop_time_problems(
    stop: StopParams,
    base_max_velocity: tuple[float, float, float],
    tool_max_speed: float,
    dt: float,
) -> list[str]:
    """Why the deadman's stop could take longer than ``STOP_WITHIN``: one sentence per speed
    bound that its deceleration does not bring to zero in time (empty: it does).

    Args:
        stop: the stop decelerations.
        base_max_velocity: ``base.max_velocity`` (v_x, v_y [m/s], ω [rad/s]).
        tool_max_speed: ``tool_max_speed`` [m/s].
        dt: control period [s]. The stop itself has ``STOP_WITHIN − 2 dt``: the staleness is
            seen at the first tick after the timeout, up to one period late, and the ramp's
            last step, v/(a dt) steps of a dt each, may come a period later than v/a when the
            rounding of those steps leaves a residue.
    """
    budget = STOP_WITHIN - 2.0 * dt
    lin, yaw = stop.deceleration, stop.yaw_deceleration
    bounds = (  # (speed key, speed, its unit, deceleration key, deceleration, its unit)
        ("base.max_velocity[0]", base_max_velocity[0], "m/s", "stop.deceleration", lin, "m/s²"),
        ("base.max_velocity[1]", base_max_velocity[1], "m/s", "stop.deceleration", lin, "m/s²"),
        ("tool_max_speed", tool_max_speed, "m/s", "stop.deceleration", lin, "m/s²"),
        (
            "base.max_velocity[2]",
            base_max_velocity[2],
            "rad/s",
            "stop.yaw_deceleration",
            yaw,
            "rad/s²",
        ),
    )
    problems = []
    for speed_key, speed, v_unit, decel_key, decel, a_unit in bounds:
        if speed / decel > budget:
            least = math.ceil(speed / budget * 1000) / 1000
            problems.append(
                f"{speed_key} = {speed} {v_unit} over {decel_key} = {decel} {a_unit} stops in"
                f" {speed / decel:.3f} s: allowed at most {budget:.3f} s ({STOP_WITHIN} s less two"
                f" control periods dt); raise {decel_key} to {least} {a_unit} or more, or lower"
                f" {speed_key}"
            )
    return problems


__all__ = [
    "DECELERATION_RANGE",
    "STOP_WITHIN",
    "YAW_DECELERATION_RANGE",
    "StopParams",
    "stop_time_problems",
]

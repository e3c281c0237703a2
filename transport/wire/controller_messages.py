"""Controller -> console messages built from plain values: the 10 Hz status, events and the
robot description (the per-tick state is built from the controller's objects:
``transport.service.state_messages``).
"""

from __future__ import annotations

from typing import Any

from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class
from transport.wire.validate import EVENT_LEVELS, FAULT_KINDS, TARGETS


def status_msg(
    *,
    stamp: float,
    controller_id: str,
    robot: str,
    target: str,
    lease_holder: str = "",
    lease_id: str = "",
    ticks: int = 0,
    overruns: int = 0,
    operator_refused: int = 0,
    tick_p50_us: float = 0.0,
    tick_p99_us: float = 0.0,
    loop_rate_hz: float = 0.0,
    robot_fault: str = "none",
    robot_fault_reason: str = "",
    safety_mode: str = "",
    robot_mode: str = "",
    speed_scaling: float = float("nan"),
    recording_path: str = "",
    recording_dropped: int = 0,
    recording_error: str = "",
) -> Any:
    """A ``ControllerStatus``; ``target`` sim or ros, times [µs], rate [Hz]; ``robot_fault``
    one of ``transport.wire.validate.FAULT_KINDS``, ``speed_scaling`` a fraction (NaN: none
    received); ``lease_holder`` the holder's display name and ``lease_id`` its lease's public id
    (never the lease's token).

    Raises:
        CodecError: unknown target or robot fault kind.
    """
    if target not in TARGETS:
        raise CodecError(f"target {target!r}: allowed {', '.join(TARGETS)}")
    if robot_fault not in FAULT_KINDS:
        raise CodecError(f"robot fault {robot_fault!r}: allowed {', '.join(FAULT_KINDS)}")
    return msg_class(t.CONTROLLER_STATUS)(
        header=header(stamp),
        controller_id=controller_id,
        robot=robot,
        target=target,
        lease_holder=lease_holder,
        lease_id=lease_id,
        ticks=int(ticks),
        overruns=int(overruns),
        operator_refused=int(operator_refused),
        tick_p50_us=float(tick_p50_us),
        tick_p99_us=float(tick_p99_us),
        loop_rate_hz=float(loop_rate_hz),
        robot_fault=robot_fault,
        robot_fault_reason=robot_fault_reason,
        safety_mode=safety_mode,
        robot_mode=robot_mode,
        speed_scaling=float(speed_scaling),
        recording_path=recording_path,
        recording_dropped=int(recording_dropped),
        recording_error=recording_error,
    )


def event_level(text: str) -> str:
    """The level of one of the controller's event strings: ``fault`` for faults and E-stop,
    ``warn`` for refusals, losses and give-ups, ``info`` otherwise."""
    lower = text.lower()
    if lower.startswith(("fault", "e-stop")) or "after fault" in lower:
        return "fault"
    if any(w in lower for w in ("refused", "lost", "ignored", "found no contact", "stale")):
        return "warn"
    return "info"


def event_msg(text: str, *, stamp: float, level: str | None = None) -> Any:
    """A ``ControllerEvent``; ``level`` info, warn or fault (None: ``event_level(text)``).

    Raises:
        CodecError: unknown level.
    """
    level = event_level(text) if level is None else level
    if level not in EVENT_LEVELS:
        raise CodecError(f"event level {level!r}: allowed {', '.join(EVENT_LEVELS)}")
    return msg_class(t.CONTROLLER_EVENT)(header=header(stamp), level=level, text=text)


def description_msg(
    *, stamp: float, robot: str, mjcf: str, scenario_toml: str = "", params_toml: str = ""
) -> Any:
    """A ``RobotDescription``: the MJCF text, the scenario (TOML) and the parameters (TOML)."""
    return msg_class(t.ROBOT_DESCRIPTION)(
        header=header(stamp),
        robot=robot,
        mjcf=mjcf,
        scenario_toml=scenario_toml,
        params_toml=params_toml,
    )

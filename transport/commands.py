"""Console -> controller messages and their replies, to and from the controller's Python objects.

Stamps of commands are on the sender's monotonic clock [s]; ``msg_to_operator_input`` moves them
onto the controller's clock with ``clock_offset`` (controller clock − console clock [s]).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from controller.errors import ParameterError
from controller.modes import Request
from controller.raster import Raster, RasterParams
from controller.robot import OperatorInput
from controller.spiral import Spiral, SpiralParams
from transport import msgtypes as t
from transport.errors import CodecError
from transport.geometry import header, planar_of_twist, planar_twist, seconds, vector3
from transport.msgtypes import msg_class
from transport.validate import LEASE_ACTIONS, MODE_REQUESTS, parse_toml_value

TARE: Literal["tare"] = "tare"


def operator_command_to_msg(
    tool_velocity: Sequence[float] | np.ndarray,
    base_velocity: Sequence[float] | np.ndarray,
    *,
    stamp: float,
    seq: int,
    enable: bool = True,
    console_id: str = "",
) -> Any:
    """An ``OperatorCommand``.

    Args:
        tool_velocity: tangential tool velocity (x, y) in the tool frame [m/s], (2,).
        base_velocity: base twist (v_x, v_y [m/s], ω [rad/s]) in base_link, (3,).
        stamp: when the device was sampled, the console's monotonic clock [s].
        seq: sequence number, increasing, >= 0.
        enable: the deadman switch is held.
        console_id: the sending console.
    """
    return msg_class(t.OPERATOR_COMMAND)(
        header=header(stamp),
        seq=int(seq),
        tool_velocity=vector3((tool_velocity[0], tool_velocity[1], 0.0)),
        base_velocity=planar_twist(base_velocity),
        enable=bool(enable),
        console_id=console_id,
    )


def msg_to_operator_input(msg: Any, clock_offset: float = 0.0) -> OperatorInput:
    """The ``OperatorInput`` of an ``OperatorCommand`` (decode it with ``decode_safe`` first).

    Args:
        msg: the command.
        clock_offset: controller monotonic clock − console monotonic clock [s].

    Returns:
        The input on the controller's clock; with the deadman released both velocities are zero
        (the stamp and seq still count, so the release itself is fresh input).
    """
    if msg.enable:
        tool = np.array((msg.tool_velocity.x, msg.tool_velocity.y))
        base = planar_of_twist(msg.base_velocity)
    else:
        tool, base = np.zeros(2), np.zeros(3)
    return OperatorInput(tool, base, seconds(msg.header.stamp) + clock_offset, int(msg.seq))


def mode_request_to_msg(
    request: Request | str, *, stamp: float, seq: int, console_id: str = ""
) -> Any:
    """A ``ModeRequest`` for a ``controller.modes.Request`` or ``"tare"``.

    Raises:
        CodecError: not a known request.
    """
    value = str(request.value if isinstance(request, Request) else request)
    if value not in MODE_REQUESTS:
        raise CodecError(f"mode request {value!r}: allowed {', '.join(MODE_REQUESTS)}")
    return msg_class(t.MODE_REQUEST)(
        header=header(stamp), seq=int(seq), request=value, console_id=console_id
    )


def msg_to_request(msg: Any) -> Request | Literal["tare"]:
    """The ``controller.modes.Request`` of a ``ModeRequest``, or ``"tare"``.

    Raises:
        CodecError: not a known request (``decode_safe`` refuses those already).
    """
    if msg.request == TARE:
        return TARE
    try:
        return Request(msg.request)
    except ValueError:
        raise CodecError(
            f"mode request {msg.request!r}: allowed {', '.join(MODE_REQUESTS)}"
        ) from None


def mode_reply(seq: int, accepted: bool, reason: str = "", mode: str = "") -> Any:
    """A ``ModeReply`` to the ModeRequest numbered ``seq``; ``mode`` is the current mode."""
    return msg_class(t.MODE_REPLY)(
        seq=int(seq), accepted=bool(accepted), reason=reason, mode=str(mode)
    )


TRAJECTORY_FIELDS: dict[str, Any] = {  # a TrajectoryRequest's kind-specific fields, unused: zero
    "width": 0.0,
    "step_over": 0.0,
    "passes": 0,
    "start_direction": "",
    "pitch": 0.0,
    "outer_radius": 0.0,
    "direction": "",
}


def trajectory_request_to_msg(
    params: RasterParams | SpiralParams, *, stamp: float, seq: int, console_id: str = ""
) -> Any:
    """A ``TrajectoryRequest`` for raster or spiral parameters (unused fields zero/empty)."""
    fields = dict(TRAJECTORY_FIELDS)
    if isinstance(params, RasterParams):
        kind = "raster"
        fields.update(
            width=float(params.width),
            step_over=float(params.step_over),
            passes=int(params.passes),
            start_direction=params.start_direction,
        )
    elif isinstance(params, SpiralParams):
        kind = "spiral"
        fields.update(
            pitch=float(params.pitch),
            outer_radius=float(params.outer_radius),
            direction=params.direction,
        )
    else:
        raise CodecError(f"{type(params).__name__}: allowed RasterParams or SpiralParams")
    return msg_class(t.TRAJECTORY_REQUEST)(
        header=header(stamp),
        seq=int(seq),
        kind=kind,
        speed=float(params.speed),
        console_id=console_id,
        **fields,
    )


def msg_to_trajectory(msg: Any) -> Raster | Spiral:
    """The trajectory a ``TrajectoryRequest`` asks for.

    Raises:
        CodecError: unknown kind, or a parameter out of its range (the controller's
            ParameterError message, naming the field, its value and the range).
    """
    try:
        if msg.kind == "raster":
            return Raster(
                RasterParams(msg.width, msg.step_over, msg.passes, msg.speed, msg.start_direction)
            )
        if msg.kind == "spiral":
            return Spiral(SpiralParams(msg.pitch, msg.outer_radius, msg.speed, msg.direction))
    except ParameterError as exc:
        raise CodecError(f"trajectory refused: {exc}") from exc
    raise CodecError(f"trajectory kind {msg.kind!r}: allowed raster, spiral")


def toml_value(value: Any) -> str:
    """One TOML value literal for a parameter value (bool, int, float, str or a list of them).

    Raises:
        CodecError: another type (tables go as dotted keys instead).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        # A JSON string is a TOML basic string, but for DEL, which TOML wants escaped too.
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise CodecError(
        f"parameter value {value!r} of type {type(value).__name__}: allowed bool, int, float, "
        "str or a list of them"
    )


def parameter_change_to_msg(
    overrides: Mapping[str, Any], *, stamp: float, seq: int, console_id: str = ""
) -> Any:
    """A ``ParameterChange`` from dotted-key overrides (``{"admittance.damping": 90.0}``)."""
    keys = list(overrides)
    return msg_class(t.PARAMETER_CHANGE)(
        header=header(stamp),
        seq=int(seq),
        keys=keys,
        values_toml=[toml_value(overrides[k]) for k in keys],
        console_id=console_id,
    )


def msg_to_overrides(msg: Any) -> dict[str, Any]:
    """The dotted-key overrides of a ``ParameterChange``, for
    ``controller.params.with_overrides``.

    Raises:
        CodecError: keys and values differ in number, or a value is not one TOML value.
    """
    if len(msg.keys) != len(msg.values_toml):
        raise CodecError(
            f"{len(msg.keys)} keys but {len(msg.values_toml)} values_toml: allowed one per key"
        )
    return {k: parse_toml_value(v) for k, v in zip(msg.keys, msg.values_toml, strict=True)}


def parameter_reply(accepted: bool, reason: str = "") -> Any:
    """A ``ParameterReply``."""
    return msg_class(t.PARAMETER_REPLY)(accepted=bool(accepted), reason=reason)


def lease_request_to_msg(action: str, *, stamp: float, seq: int, console_id: str) -> Any:
    """A ``LeaseRequest``: ``action`` one of acquire, renew, release.

    Raises:
        CodecError: unknown action.
    """
    if action not in LEASE_ACTIONS:
        raise CodecError(f"lease action {action!r}: allowed {', '.join(LEASE_ACTIONS)}")
    return msg_class(t.LEASE_REQUEST)(
        header=header(stamp), seq=int(seq), action=action, console_id=console_id
    )


def lease_reply(accepted: bool, reason: str = "", holder: str = "") -> Any:
    """A ``LeaseReply``; ``holder`` is who holds the lease afterwards (empty: nobody)."""
    return msg_class(t.LEASE_REPLY)(accepted=bool(accepted), reason=reason, holder=holder)

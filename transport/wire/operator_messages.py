"""Console -> controller messages and their replies, built from plain values.

Stamps of commands are on the sender's monotonic clock [s]. The controller's side (messages to and
from its own objects) is ``transport.service.operator_requests``.

Authority travels as secrets, never as names: ``console_id`` is a display name a console gives
itself and grants nothing; ``lease_token`` (the secret its acquire returned) is what lets a
command through, and ``console_secret`` (the console's own) is what lets it reset a stop it
pressed (docs/protocol.md, "The lease").
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import header, planar_twist, to_time, vector3
from transport.wire.msgtypes import msg_class
from transport.wire.validate import LEASE_ACTIONS, MODE_REQUESTS, parse_toml_value

TARE: Literal["tare"] = "tare"


def operator_command_to_msg(
    tool_velocity: Sequence[float] | np.ndarray,
    base_velocity: Sequence[float] | np.ndarray,
    *,
    stamp: float,
    seq: int,
    enable: bool = True,
    console_id: str = "",
    lease_token: str = "",
) -> Any:
    """An ``OperatorCommand``.

    Args:
        tool_velocity: tangential tool velocity (x, y) in the tool frame [m/s], (2,).
        base_velocity: base twist (v_x, v_y [m/s], ω [rad/s]) in base_link, (3,).
        stamp: when the device was sampled, the console's monotonic clock [s].
        seq: sequence number, increasing within the lease, >= 0.
        enable: the deadman switch is held.
        console_id: the sending console's display name.
        lease_token: the token of the lease the console holds (``LeaseReply.lease_token``).
    """
    return msg_class(t.OPERATOR_COMMAND)(
        header=header(stamp),
        seq=int(seq),
        tool_velocity=vector3((tool_velocity[0], tool_velocity[1], 0.0)),
        base_velocity=planar_twist(base_velocity),
        enable=bool(enable),
        console_id=console_id,
        lease_token=lease_token,
    )


def mode_request_to_msg(
    request: str,
    *,
    stamp: float,
    seq: int,
    console_id: str = "",
    lease_token: str = "",
    console_secret: str = "",
) -> Any:
    """A ``ModeRequest``: ``request`` one of ``validate.MODE_REQUESTS`` (a
    ``controller.modes.Request`` is a str enum of them) or ``"tare"``.

    ``lease_token`` is the lease's token (every request but estop needs it); ``console_secret``
    the console's own secret, sent with estop (so that this console may reset the stop) and with
    reset (it pressed the stop), empty otherwise.

    Raises:
        CodecError: not a known request.
    """
    value = str(getattr(request, "value", request))
    if value not in MODE_REQUESTS:
        raise CodecError(f"mode request {value!r}: allowed {', '.join(MODE_REQUESTS)}")
    return msg_class(t.MODE_REQUEST)(
        header=header(stamp),
        seq=int(seq),
        request=value,
        console_id=console_id,
        lease_token=lease_token,
        console_secret=console_secret,
    )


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


def trajectory_request_msg(
    kind: str,
    speed: float,
    *,
    stamp: float,
    seq: int,
    console_id: str,
    lease_token: str = "",
    **fields: Any,
) -> Any:
    """A ``TrajectoryRequest``: ``kind`` raster or spiral, ``speed`` [m/s], and that kind's
    fields (raster: ``width`` [m], ``step_over`` [m], ``passes``, ``start_direction``; spiral:
    ``pitch`` [m], ``outer_radius`` [m], ``direction``); the others are zero or empty.
    ``lease_token`` is the lease's token. The controller checks the ranges.

    Raises:
        TypeError: a field the message does not have.
    """
    unknown = sorted(set(fields) - set(TRAJECTORY_FIELDS))
    if unknown:
        raise TypeError(f"trajectory fields {unknown}: allowed {sorted(TRAJECTORY_FIELDS)}")
    values = {
        name: type(default)(fields.get(name, default))
        for name, default in TRAJECTORY_FIELDS.items()
    }
    return msg_class(t.TRAJECTORY_REQUEST)(
        header=header(stamp),
        seq=int(seq),
        kind=kind,
        speed=float(speed),
        console_id=console_id,
        lease_token=lease_token,
        **values,
    )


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
    overrides: Mapping[str, Any],
    *,
    stamp: float,
    seq: int,
    console_id: str = "",
    lease_token: str = "",
) -> Any:
    """A ``ParameterChange`` from dotted-key overrides (``{"admittance.damping": 90.0}``);
    ``lease_token`` is the lease's token."""
    keys = list(overrides)
    return msg_class(t.PARAMETER_CHANGE)(
        header=header(stamp),
        seq=int(seq),
        keys=keys,
        values_toml=[toml_value(overrides[k]) for k in keys],
        console_id=console_id,
        lease_token=lease_token,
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


def lease_request_to_msg(
    action: str,
    *,
    stamp: float,
    seq: int,
    console_id: str,
    lease_token: str = "",
    console_secret: str = "",
) -> Any:
    """A ``LeaseRequest``: ``action`` one of acquire, renew, release.

    Args:
        action: acquire, renew or release.
        stamp: the console's monotonic clock when sent [s].
        seq: the console's sequence number.
        console_id: the console's display name (shown as the holder; it grants nothing).
        lease_token: the token of the lease the console holds (renew, release; an acquire by
            the holder keeps its lease); empty for a first acquire.
        console_secret: acquire: the console's own secret, naming it as the one that may reset
            a stop that latches while it holds the lease; empty otherwise.

    Raises:
        CodecError: unknown action.
    """
    if action not in LEASE_ACTIONS:
        raise CodecError(f"lease action {action!r}: allowed {', '.join(LEASE_ACTIONS)}")
    return msg_class(t.LEASE_REQUEST)(
        header=header(stamp),
        seq=int(seq),
        action=action,
        console_id=console_id,
        lease_token=lease_token,
        console_secret=console_secret,
    )


def lease_reply(
    accepted: bool,
    reason: str = "",
    holder: str = "",
    *,
    lease_token: str = "",
    lease_id: str = "",
    stamp: float = 0.0,
) -> Any:
    """A ``LeaseReply``.

    Args:
        accepted: the request was granted.
        reason: why not; never holds a token.
        holder: the display name of who holds the lease afterwards (empty: nobody).
        lease_token: the lease's secret, only in the reply to the acquire that granted it.
        lease_id: the public id of the lease in force afterwards (empty: none).
        stamp: the controller's monotonic clock when answering [s].
    """
    return msg_class(t.LEASE_REPLY)(
        accepted=bool(accepted),
        reason=reason,
        holder=holder,
        lease_token=lease_token,
        lease_id=lease_id,
        stamp=to_time(stamp),
    )

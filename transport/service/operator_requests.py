"""The operator's requests as the controller's objects, and the controller's trajectories as
requests: the service's side of ``transport.wire.operator_messages``.

Stamps of commands are on the sender's monotonic clock [s]; ``msg_to_operator_input`` moves them
onto the controller's clock with ``clock_offset`` (controller clock − console clock [s]).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from controller.errors import ParameterError
from controller.modes import Request
from controller.raster import Raster, RasterParams
from controller.robot_io import OperatorInput
from controller.spiral import Spiral, SpiralParams
from transport.wire.errors import CodecError
from transport.wire.geometry import planar_of_twist, seconds
from transport.wire.operator_messages import TARE, trajectory_request_msg
from transport.wire.validate import MODE_REQUESTS


def msg_to_operator_input(msg: Any, clock_offset: float = 0.0) -> OperatorInput:
    """The ``OperatorInput`` of an ``OperatorCommand`` (decode it with ``decode_safe`` first).

    Args:
        msg: the command.
        clock_offset: controller monotonic clock − console monotonic clock [s].

    Returns:
        The input on the controller's clock; with the deadman released both velocities are zero
        and ``enabled`` is False, so the law stops at its deadman's deceleration and pauses an
        approach (the stamp and seq still count: the release is fresh input, the operator's
        presence).
    """
    if msg.enable:
        tool = np.array((msg.tool_velocity.x, msg.tool_velocity.y))
        base = planar_of_twist(msg.base_velocity)
    else:
        tool, base = np.zeros(2), np.zeros(3)
    return OperatorInput(
        tool, base, seconds(msg.header.stamp) + clock_offset, int(msg.seq), enabled=bool(msg.enable)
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


def trajectory_request_to_msg(
    params: RasterParams | SpiralParams, *, stamp: float, seq: int, console_id: str = ""
) -> Any:
    """A ``TrajectoryRequest`` for raster or spiral parameters (unused fields zero/empty)."""
    if isinstance(params, RasterParams):
        return trajectory_request_msg(
            "raster",
            params.speed,
            stamp=stamp,
            seq=seq,
            console_id=console_id,
            width=params.width,
            step_over=params.step_over,
            passes=params.passes,
            start_direction=params.start_direction,
        )
    if isinstance(params, SpiralParams):
        return trajectory_request_msg(
            "spiral",
            params.speed,
            stamp=stamp,
            seq=seq,
            console_id=console_id,
            pitch=params.pitch,
            outer_radius=params.outer_radius,
            direction=params.direction,
        )
    raise CodecError(f"{type(params).__name__}: allowed RasterParams or SpiralParams")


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

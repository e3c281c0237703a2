"""Acceptance of the operator's input: the newest valid sample wins, the rest is counted."""

from __future__ import annotations

import math

from controller.robot_io import OperatorInput


def accept_operator(
    current: OperatorInput, incoming: OperatorInput | None, refused: int
) -> tuple[OperatorInput, int]:
    """Keeps the newest valid operator input; refuses old, repeated or non-finite ones."""
    if incoming is None or incoming is current:
        return current, refused
    if incoming.seq <= current.seq or incoming.stamp < current.stamp:
        return current, refused + 1
    tool, base = incoming.tool_velocity, incoming.base_velocity
    if tool.shape != (2,) or base.shape != (3,):
        return current, refused + 1
    if not all(map(math.isfinite, tool.tolist() + base.tolist())):
        return current, refused + 1
    return incoming, refused

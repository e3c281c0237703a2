"""The 3-D view's estimated-normal and base-command arrows, from ControllerState-like values."""

from __future__ import annotations

import math
from types import SimpleNamespace as Ns

import numpy as np
import pytest

from console.view import BASE_ARROW_SECONDS, base_command_arrow, estimated_normal


def state(torque=(0.0, 0.0), tilt=0.0, q=(0.0, 0.0, 0.0), base=(0.0, 0.0)):
    return Ns(
        wrench_contact=Ns(torque=Ns(x=torque[0], y=torque[1], z=0.0)),
        tilt_estimate=tilt,
        joint_positions=list(q) + [0.0] * 6,
        operator_base_command=Ns(linear=Ns(x=base[0], y=base[1], z=0.0)),
    )


def test_no_torque_means_the_normal_is_along_the_tool_axis():
    R = np.eye(3)
    assert estimated_normal(state(), R) == pytest.approx([0.0, 0.0, -1.0])


def test_the_normal_leans_by_the_tilt_the_way_eq_8_would_turn_the_tool():
    # τ_x > 0: eq. (8) turns the tool about +x; the normal is where the tool axis would go.
    n = estimated_normal(state(torque=(0.2, 0.0), tilt=0.1), np.eye(3))
    assert np.linalg.norm(n) == pytest.approx(1.0)
    assert math.acos(-n[2]) == pytest.approx(0.1)
    turned = np.array([0.0, -math.sin(0.1), math.cos(0.1)])  # z about +x by 0.1 rad
    assert n == pytest.approx(-turned)


def test_the_base_arrow_is_the_operator_command_in_odom_from_the_base():
    arrow = base_command_arrow(state(q=(1.0, 2.0, math.pi / 2), base=(0.1, 0.0)))
    start, end = arrow[0]
    assert start[:2] == pytest.approx([1.0, 2.0])
    # base_link x is odom y at yaw 90°.
    assert (end - start)[:2] == pytest.approx([0.0, 0.1 * BASE_ARROW_SECONDS])

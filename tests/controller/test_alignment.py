"""Torque alignment (eq. 8): the tool turns onto the normal of a tilted surface."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from controller import description
from controller.alignment import (
    AlignmentParams,
    alignment_rates,
    lowpass_coefficient,
    scheduled_gain,
)
from controller.wrench import contact_wrench, tool_gravity_wrench

TOOL = description.tool_inertial()


def dome_reading(R_world_tool: np.ndarray, normal_world: np.ndarray, press: float) -> np.ndarray:
    """F/T reading for a dome pad pressed on a plane: the force acts along the normal through the
    dome centre, which sits pad_radius behind the tip on the tool axis."""
    f_tool = R_world_tool.T @ (press * normal_world)
    centre = TOOL.contact_tool0 - np.array([0.0, 0.0, TOOL.pad_radius])
    reading = np.concatenate((f_tool, np.cross(centre, f_tool)))
    return reading + tool_gravity_wrench(R_world_tool, TOOL)


@pytest.mark.parametrize("tilt_axis", [np.array([1.0, 0.0, 0.0]), np.array([0.3, -1.0, 0.0])])
def test_alignment_converges_onto_a_tilted_plane(tilt_axis):
    params = AlignmentParams()
    normal = np.array([0.0, 0.0, 1.0])  # plane normal; the tool should point along −normal
    R = pin.exp3(np.array([np.pi, 0.0, 0.0]))  # tool z down
    R = pin.exp3(0.2 * tilt_axis / np.linalg.norm(tilt_axis)) @ R  # 11.5° off the normal
    dt, a = 0.002, lowpass_coefficient(params.torque_cutoff_hz, 0.002)
    tau = np.zeros(2)
    gain = scheduled_gain(0.05, params)

    def tilt(R):
        return np.arccos(np.clip(-normal @ R[:, 2], -1.0, 1.0))

    start = tilt(R)
    for _ in range(int(3.0 / dt)):
        w = contact_wrench(dome_reading(R, normal, 25.0), np.zeros(6), R, np.eye(3), TOOL)
        tau = tau + a * (w.wrench_contact[3:5] - tau)
        rates = alignment_rates(tau, gain, params)
        R = R @ pin.exp3(np.array([rates[0], rates[1], 0.0]) * dt)  # rates in the tool frame
    assert start == pytest.approx(0.2, abs=1e-9)
    assert tilt(R) < np.deg2rad(0.1)


def test_gain_is_scheduled_by_tangential_speed_and_bounded():
    p = AlignmentParams(gain_ref=4.0, speed_ref=0.05, gain_min=1.2, gain_max=8.0)
    assert scheduled_gain(0.05, p) == pytest.approx(4.0)
    assert scheduled_gain(0.075, p) == pytest.approx(6.0)
    assert scheduled_gain(0.0, p) == pytest.approx(1.2)
    assert scheduled_gain(1.0, p) == pytest.approx(8.0)


def test_alignment_rate_is_bounded():
    p = AlignmentParams(max_rate=0.5)
    np.testing.assert_allclose(alignment_rates(np.array([10.0, -10.0]), 8.0, p), [0.5, -0.5])
